#!/usr/bin/env python3
"""Builds the extra developer footage named in ../shared/data/MORE-SEQUENCES.md.

36 single-target sequences (UAV123@10fps, DTB70, UAVDT) and the multi-target
ETH-Sunnyday (MOT15), read from the bare git directories that the search
tool's `fetch` brings (one per repository, under MIRRORS), written in the
layout of ../shared/data/sequences: frames renumbered 00000001.jpg with
their original bytes, groundtruth.txt (x,y,w,h; "NaN,NaN,NaN,NaN" where the
target is out of view), provenance.txt; the crowd clip as gt.txt (MOT).

  scripts/build-more-sequences.py [--mirrors DIR] [--out DIR] [--check-images]

Checks, each a refusal naming the sequence: the frame count equals the
annotation line count; every frame has the first frame's size; every visible
box has w,h > 0 and overlaps the image; the first frame is annotated.
--check-images draws the box on the first, middle and last frame of each
sequence into OUT/check/ to be looked at (Debian's python3-opencv: run it
with /usr/bin/python3).
"""
import argparse
import hashlib
import math
import os
import struct
import subprocess
import sys

# The sub-sequence frame ranges are those of UAV123@10fps's configuration
# (configSeqs.m, the same in every repository that ships it); None: every
# image in the folder, in name order.
UAV = [
    # repository, commit, image folder, annotation file, name, first, last
    ("vision4robotics/ARCF-tracker", "8acdb462ba7c", "seq/boat1", "seq/boat1.txt", "boat1", None, None),
    ("vision4robotics/ARCF-tracker", "8acdb462ba7c", "seq/building4", "seq/building4.txt", "building4", None, None),
    ("vision4robotics/ARCF-tracker", "8acdb462ba7c", "seq/person12", "seq/person12_1.txt", "person12_1", 1, 201),
    ("vision4robotics/ARCF-tracker", "8acdb462ba7c", "seq/truck4", "seq/truck4_1.txt", "truck4_1", 1, 193),
    ("vision4robotics/ARCF-tracker", "8acdb462ba7c", "seq/truck4", "seq/truck4_2.txt", "truck4_2", 193, 421),
    ("vision4robotics/ARCF-tracker", "8acdb462ba7c", "seq/wakeboard10", "seq/wakeboard10.txt", "wakeboard10", None, None),
    ("vision4robotics/ARCF-tracker", "8acdb462ba7c", "seq/wakeboard7", "seq/wakeboard7.txt", "wakeboard7", None, None),
    ("vision4robotics/CPCF-Tracker", "79d4726b8caa", "CPCF-tracker1/seq/bike1", "CPCF-tracker1/seq/bike1.txt", "bike1", 1, 1029),
    ("vision4robotics/CPCF-Tracker", "79d4726b8caa", "CPCF-tracker1/seq/car16", "CPCF-tracker1/seq/car16_1.txt", "car16_1", 1, 139),
    ("vision4robotics/CPCF-Tracker", "79d4726b8caa", "CPCF-tracker1/seq/car16", "CPCF-tracker1/seq/car16_2.txt", "car16_2", 139, 665),
    ("vision4robotics/OMFL-Tracker", "bfa38f27aa39", "UAV123_10fps/data_seq/building5", "UAV123_10fps/anno/building5.txt", "building5", 1, 161),
    ("vision4robotics/OMFL-Tracker", "bfa38f27aa39", "UAV123_10fps/data_seq/car10", "UAV123_10fps/anno/car10.txt", "car10", 1, 469),
    ("vision4robotics/OMFL-Tracker", "bfa38f27aa39", "UAV123_10fps/data_seq/group1", "UAV123_10fps/anno/group1_1.txt", "group1_1", 1, 445),
    ("vision4robotics/JAKC-Tracker", "2fd2bed5dc61", "UAV123_10fps/data_seq/group1", "UAV123_10fps/anno/group1_3.txt", "group1_3", 839, 1309),
    ("vision4robotics/MKCT-tracker", "382812d54e84", "UAV123_10fps/data_seq/group1", "UAV123_10fps/anno/group1_4.txt", "group1_4", 1309, 1625),
    ("vision4robotics/TSD-Tracker", "16d4be806cc9", "UAV123_10fps/data_seq/group2", "UAV123_10fps/anno/group2_2.txt", "group2_2", 303, 591),
    ("vision4robotics/TSD-Tracker", "16d4be806cc9", "UAV123_10fps/data_seq/person9", "UAV123_10fps/anno/person9.txt", "person9", 1, 221),
    ("vision4robotics/PBBAT-Tracker", "d22fbc80da64", "UAV123_10fps/data_seq/group3", "UAV123_10fps/anno/group3_2.txt", "group3_2", 523, 943),
    ("vision4robotics/DRCF-Tracker", "acf18a4ad860", "sequences/wakeboard5/img", "sequences/wakeboard5/groundtruth_rect.txt", "wakeboard5", 1, 559),
    ("vision4robotics/BiCF-Tracker", "fdc5dea16b07", "sequences/person11/img", "sequences/person11/groundtruth_rect.txt", "person11", 1, 241),
    ("vision4robotics/SIMV-Tracker", "6287965622ac", "sequence/boat5/img", "sequence/boat5/groundtruth_rect.txt", "boat5", 1, 169),
    ("vision4robotics/SPCF-Tracker", "a99312225442", "UAV123_10fps/data_seq/wakeboard3", "UAV123_10fps/anno/wakeboard3.txt", "wakeboard3", 1, 275),
    ("vision4robotics/TB-BiCF-Tracker", "87505a141162", "sequences/truck2/img", "sequences/truck2/groundtruth_rect.txt", "truck2", 1, 129),
    ("vision4robotics/BEVT-tracker", "31cfaf10e780", "seq/car14", "seq/car14.txt", "car14", 1, 443),
    ("vision4robotics/BEVT-tracker", "31cfaf10e780", "seq/wakeboard4", "seq/wakeboard4.txt", "wakeboard4", 1, 233),
]
DTB_UAVDT = [
    ("vision4robotics/ReCF-Tracker", "1e793a29ba15", "sequences/Surfing06/img", "sequences/Surfing06/groundtruth_rect.txt", "dtb_Surfing06"),
    ("vision4robotics/MSCF-tracker", "79f624208709", "seq/Gull2/img", "seq/Gull2.txt", "dtb_Gull2"),
    ("vision4robotics/MSCF-tracker", "79f624208709", "seq/MountainBike6/img", "seq/MountainBike6.txt", "dtb_MountainBike6"),
    ("vision4robotics/MSCF-tracker", "79f624208709", "seq/S0310", "seq/S0310.txt", "uavdt_S0310"),
    ("vision4robotics/MSCF-tracker", "79f624208709", "seq/S1301", "seq/S1301.txt", "uavdt_S1301"),
    ("vision4robotics/TSD-Tracker", "16d4be806cc9", "DTB70/Animal3/img", "DTB70/Animal3/groundtruth_rect.txt", "dtb_Animal3"),
    ("vision4robotics/TSD-Tracker", "16d4be806cc9", "DTB70/BMX3/img", "DTB70/BMX3/groundtruth_rect.txt", "dtb_BMX3"),
    ("vision4robotics/TSD-Tracker", "16d4be806cc9", "DTB70/Gull1/img", "DTB70/Gull1/groundtruth_rect.txt", "dtb_Gull1"),
    ("vision4robotics/IBRI-tracker", "770fbf2a0aa1", "IBRI_v1/seq/S0601", "IBRI_v1/seq/S0601_gt.txt", "uavdt_S0601"),
    ("vision4robotics/IBRI-tracker", "770fbf2a0aa1", "IBRI_v1/seq/S1001", "IBRI_v1/seq/S1001_gt.txt", "uavdt_S1001"),
    ("vision4robotics/IBRI-tracker", "770fbf2a0aa1", "IBRI_v2/seq/S1606", "IBRI_v2/seq/S1606_gt.txt", "uavdt_S1606"),
]
MOT = ("JCLArriaga5/MOT15-Detectron2-Sort-DeepSort", "7e336a089850",
       "dataset/train/ETH-Sunnyday/img1", "dataset/train/ETH-Sunnyday/gt/gt.txt", "eth_sunnyday")
LICENCES = {
    "uav": "UAV123 (Mueller, Smith, Ghanem, ECCV 2016): research use under its authors' terms",
    "dtb": "DTB70 (Li and Yeung, AAAI 2017): research use under its authors' terms",
    "uavdt": "UAVDT (Du et al., ECCV 2018): research use under its authors' terms",
    "mot": "MOTChallenge 2D MOT 2015 (Leal-Taixe et al.): CC BY-NC-SA 3.0",
}


def dataset_key(dataset):
    return {"UAV123@10fps": "uav", "DTB70": "dtb", "UAVDT": "uavdt"}[dataset]


class Refused(Exception):
    pass


class Repo:
    def __init__(self, mirrors, name):
        base = os.path.join(mirrors, name.replace("/", "+"), "repo")
        self.git_dir = os.path.join(base, ".git") if os.path.isdir(os.path.join(base, ".git")) else base
        if not os.path.isdir(self.git_dir):
            raise Refused(f"{name}: no mirror at {base} (bring it with the search tool's fetch)")
        self.name = name

    def git(self, *args):
        return subprocess.run(["git", "--git-dir", self.git_dir, *args], check=True,
                              capture_output=True).stdout

    def commit(self, prefix):
        return self.git("rev-parse", prefix).decode().strip()

    def ls(self, commit, folder):
        """(name, blob) of the files directly in folder."""
        out = []
        for line in self.git("ls-tree", commit, folder.rstrip("/") + "/").decode().splitlines():
            meta, path = line.split("\t", 1)
            _, kind, blob = meta.split()
            if kind == "blob":
                out.append((os.path.basename(path), blob))
        return sorted(out)

    def blob(self, blob):
        return self.git("cat-file", "blob", blob)

    def show(self, commit, path):
        return self.git("show", f"{commit}:{path}")


def jpeg_size(data, where):
    """(width, height) from a JPEG's SOF marker."""
    if data[:2] != b"\xff\xd8":
        raise Refused(f"{where}: not a JPEG")
    i = 2
    while i + 9 < len(data):
        if data[i] != 0xFF:
            i += 1
            continue
        marker = data[i + 1]
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
            i += 2
            continue
        length = struct.unpack(">H", data[i + 2:i + 4])[0]
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            h, w = struct.unpack(">HH", data[i + 5:i + 9])
            return w, h
        i += 2 + length
    raise Refused(f"{where}: no frame header")


def frame_number(file_name):
    digits = "".join(ch for ch in os.path.splitext(file_name)[0] if ch.isdigit())
    return int(digits) if digits else -1


def parse_boxes(text, where):
    boxes = []
    for n, line in enumerate(text.decode().splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        fields = [f for f in line.replace("\t", ",").replace(" ", ",").split(",") if f]
        if len(fields) < 4:
            raise Refused(f"{where}:{n}: expected x,y,w,h, got '{line}'")
        v = [float(f) for f in fields[:4]]
        boxes.append(None if any(math.isnan(x) for x in v) or v[2] <= 0 or v[3] <= 0 else v)
    return boxes


def write_frames(out_dir, name, frames):
    """The frames' original bytes as 00000001.jpg ...; returns the folder."""
    seq_dir = os.path.join(out_dir, name)
    os.makedirs(seq_dir, exist_ok=True)
    for i, data in enumerate(frames, 1):
        with open(os.path.join(seq_dir, f"{i:08d}.jpg"), "wb") as f:
            f.write(data)
    return seq_dir


def write_sequence(out_dir, name, frames, boxes, provenance):
    seq_dir = write_frames(out_dir, name, frames)
    with open(os.path.join(seq_dir, "groundtruth.txt"), "w") as f:
        for b in boxes:
            f.write("NaN,NaN,NaN,NaN\n" if b is None else ",".join(f"{x:g}" for x in b) + "\n")
    with open(os.path.join(seq_dir, "provenance.txt"), "w") as f:
        f.write(provenance)
    return seq_dir


def check_boxes(name, boxes, size, frame_count):
    if len(boxes) != frame_count:
        raise Refused(f"{name}: {len(boxes)} annotation lines for {frame_count} frames")
    if boxes[0] is None:
        raise Refused(f"{name}: the first frame is not annotated")
    w, h = size
    for i, b in enumerate(boxes, 1):
        if b is not None and (b[0] >= w or b[1] >= h or b[0] + b[2] <= 0 or b[1] + b[3] <= 0):
            raise Refused(f"{name}: frame {i}: box {b} lies outside the {w}x{h} image")


def build_single(repo, commit_prefix, folder, anno, name, first, last, dataset, out_dir):
    commit = repo.commit(commit_prefix)
    files = [(n, b) for n, b in repo.ls(commit, folder) if n.lower().endswith(".jpg")]
    if first is not None:
        files = [(n, b) for n, b in files if first <= frame_number(n) <= last]
        if len(files) != last - first + 1:
            raise Refused(f"{name}: {len(files)} images numbered {first}..{last}, expected {last - first + 1}")
    boxes = parse_boxes(repo.show(commit, anno), f"{repo.name}:{anno}")
    frames = [repo.blob(b) for _, b in files]
    size = jpeg_size(frames[0], f"{name}/{files[0][0]}")
    for (n, _), data in zip(files, frames):
        if jpeg_size(data, f"{name}/{n}") != size:
            raise Refused(f"{name}: {n} is not {size[0]}x{size[1]}")
    check_boxes(name, boxes, size, len(frames))
    hidden = sum(b is None for b in boxes)
    provenance = (
        f"name: {name}\ndataset: {dataset}\nsource_repository: https://github.com/{repo.name}\n"
        f"commit: {commit}\nframes_path: {folder}/\ngroundtruth_path: {anno}\n"
        f"frames_kept: source files {files[0][0]} .. {files[-1][0]} ({len(files)}) renumbered to "
        f"00000001.jpg .. {len(files):08d}.jpg, bytes unchanged\n"
        f"resolution: {size[0]}x{size[1]}\nout_of_view_frames: {hidden} (NaN rows)\n"
        f"licence: {LICENCES[dataset_key(dataset)]}\n")
    write_sequence(out_dir, name, frames, boxes, provenance)
    return name, len(frames), size, hidden


def build_mot(repo, out_dir):
    _, commit_prefix, folder, gt, name = MOT
    commit = repo.commit(commit_prefix)
    files = [(n, b) for n, b in repo.ls(commit, folder) if n.lower().endswith((".jpg", ".png"))]
    frames = [repo.blob(b) for _, b in files]
    size = jpeg_size(frames[0], f"{name}/{files[0][0]}")
    lines = [l for l in repo.show(commit, gt).decode().splitlines() if l.strip()]
    rows, ids = [], set()
    for n, line in enumerate(lines, 1):
        v = [float(x) for x in line.split(",")]
        if not 1 <= v[0] <= len(frames):
            raise Refused(f"{name}: gt.txt:{n}: frame {int(v[0])} outside 1..{len(frames)}")
        ids.add(int(v[1]))
        rows.append(f"{int(v[0])},{int(v[1])},{v[2]:g},{v[3]:g},{v[4]:g},{v[5]:g},1,1,-1")
    seq_dir = write_frames(out_dir, name, frames)
    with open(os.path.join(seq_dir, "gt.txt"), "w") as f:
        f.write("\n".join(rows) + "\n")
    with open(os.path.join(seq_dir, "provenance.txt"), "w") as f:
        f.write(f"name: {name}\ndataset: MOT15 train ETH-Sunnyday (Ess et al.), moving camera\n"
                f"source_repository: https://github.com/{repo.name}\ncommit: {commit}\n"
                f"frames_path: {folder}/ ({len(frames)} frames, bytes unchanged)\ngroundtruth_path: {gt}\n"
                f"groundtruth_converted: frame,id,x,y,w,h,1,1,-1 (conf 1, class pedestrian, visibility unknown)\n"
                f"boxes: {len(rows)}, identities: {len(ids)}\nresolution: {size[0]}x{size[1]}\n"
                f"licence: {LICENCES['mot']}\n")
    return name, len(frames), size, len(ids), len(rows)


def draw_checks(out_dir, names):
    import cv2  # only for --check-images
    check = os.path.join(out_dir, "check")
    os.makedirs(check, exist_ok=True)
    for name in names:
        seq_dir = os.path.join(out_dir, "sequences", name)
        boxes = [l.strip().split(",") for l in open(os.path.join(seq_dir, "groundtruth.txt"))]
        n = len(boxes)
        tiles = []
        for i in (0, n // 2, n - 1):
            img = cv2.imread(os.path.join(seq_dir, f"{i + 1:08d}.jpg"))
            if boxes[i][0] != "NaN":
                x, y, w, h = (float(v) for v in boxes[i])
                cv2.rectangle(img, (int(x), int(y)), (int(x + w), int(y + h)), (0, 255, 0), 3)
            tiles.append(cv2.resize(img, (480, int(480 * img.shape[0] / img.shape[1]))))
        cv2.imwrite(os.path.join(check, f"{name}.jpg"), cv2.hconcat(tiles))


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mirrors", default=os.environ.get("MOTIONTRACK_MIRRORS", "/work/.mirror"))
    ap.add_argument("--out", default=os.path.join(here, "..", "..", "data-extra"))
    ap.add_argument("--check-images", action="store_true")
    args = ap.parse_args()
    repos = {}

    def repo(name):
        if name not in repos:
            repos[name] = Repo(args.mirrors, name)
        return repos[name]

    built, failed = [], []
    seq_out = os.path.join(args.out, "sequences")
    for r, c, folder, anno, name, first, last in UAV:
        try:
            built.append(build_single(repo(r), c, folder, anno, "uav_" + name, first, last, "UAV123@10fps", seq_out))
        except (Refused, subprocess.CalledProcessError, ValueError) as e:
            failed.append(f"uav_{name}: {e}")
    for r, c, folder, anno, name in DTB_UAVDT:
        dataset = "DTB70" if name.startswith("dtb") else "UAVDT"
        try:
            built.append(build_single(repo(r), c, folder, anno, name, None, None, dataset, seq_out))
        except (Refused, subprocess.CalledProcessError, ValueError) as e:
            failed.append(f"{name}: {e}")
    try:
        mot = build_mot(repo(MOT[0]), os.path.join(args.out, "multi"))
        print(f"{mot[0]}: {mot[1]} frames {mot[2][0]}x{mot[2][1]}, {mot[3]} ids, {mot[4]} boxes")
    except (Refused, subprocess.CalledProcessError, ValueError) as e:
        failed.append(f"eth_sunnyday: {e}")
    for name, frames, size, hidden in built:
        print(f"{name}: {frames} frames {size[0]}x{size[1]}, {hidden} out of view")
    print(f"{len(built)} sequences, {sum(b[1] for b in built)} frames into {seq_out}")
    if args.check_images:
        draw_checks(args.out, [b[0] for b in built])
    for f in failed:
        print("refused:", f, file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

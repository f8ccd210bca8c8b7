#include "pipeline/eval/mot_metrics.h"

#include "pipeline/common/assignment.h"

#include <cmath>
#include <limits>
#include <map>
#include <set>

namespace motiontrack::eval {

namespace {

struct FrameBoxes {
  std::vector<int> ids;
  std::vector<Box> boxes;
};

std::map<int, FrameBoxes> by_frame(const std::vector<MotRecord>& records) {
  std::map<int, FrameBoxes> frames;
  for (const MotRecord& r : records) {
    frames[r.frame].ids.push_back(r.id);
    frames[r.frame].boxes.push_back(r.box);
  }
  return frames;
}

// Every frame either side has a box in.
std::set<int> frames_of(const std::map<int, FrameBoxes>& a, const std::map<int, FrameBoxes>& b) {
  std::set<int> frames;
  for (const auto& [f, boxes] : a)
    frames.insert(f);
  for (const auto& [f, boxes] : b)
    frames.insert(f);
  return frames;
}

// What the identity measures need: the frames each id is present in, and
// the frames each (truth, output) pair could match in.
struct IdentityCounts {
  std::map<int, long> truth_frames, output_frames;
  std::map<std::pair<int, int>, long> shared;
};

void add_identity_counts(MotCounts& c, const IdentityCounts& ic) {
  std::vector<int> oids, hids;
  for (const auto& [o, n] : ic.truth_frames)
    oids.push_back(o);
  for (const auto& [h, n] : ic.output_frames)
    hids.push_back(h);
  const int no = int(oids.size()), nh = int(hids.size()), n = no + nh;
  if (n == 0)
    return;
  // py-motmetrics' matrix: truth ids × output ids, each truth id may also go
  // unmatched (all its frames missed) and each output id too (all false).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> fp(size_t(n) * n, 0.0), fn(size_t(n) * n, 0.0);
  for (int r = no; r < n; ++r)
    for (int col = 0; col < nh; ++col)
      fp[size_t(r) * n + col] = nan;
  for (int r = 0; r < no; ++r)
    for (int col = nh; col < n; ++col)
      fn[size_t(r) * n + col] = nan;
  for (int r = 0; r < no; ++r) {
    const double oc = double(ic.truth_frames.at(oids[r]));
    for (int col = 0; col < nh; ++col)
      fn[size_t(r) * n + col] = oc;
    fn[size_t(r) * n + nh + r] = oc;
  }
  for (int col = 0; col < nh; ++col) {
    const double hc = double(ic.output_frames.at(hids[col]));
    for (int r = 0; r < no; ++r)
      fp[size_t(r) * n + col] = hc;
    fp[size_t(col + no) * n + col] = hc;
  }
  std::map<int, int> row_of, col_of;
  for (int r = 0; r < no; ++r)
    row_of[oids[r]] = r;
  for (int col = 0; col < nh; ++col)
    col_of[hids[col]] = col;
  for (const auto& [pair, shared] : ic.shared) {
    const size_t k = size_t(row_of.at(pair.first)) * n + col_of.at(pair.second);
    fp[k] -= double(shared);
    fn[k] -= double(shared);
  }
  std::vector<double> cost(size_t(n) * n);
  for (size_t k = 0; k < cost.size(); ++k)
    cost[k] = fp[k] + fn[k];
  const std::vector<int> column = min_cost_assignment(cost, n, n);
  double idfp = 0, idfn = 0;
  for (int r = 0; r < n; ++r) {
    if (column[r] < 0)
      continue;
    const size_t k = size_t(r) * n + column[r];
    idfp += fp[k];
    idfn += fn[k];
  }
  c.id_false_positives += long(std::lround(idfp));
  c.id_false_negatives += long(std::lround(idfn));
}

} // namespace

MotCounts& MotCounts::operator+=(const MotCounts& o) {
  frames += o.frames;
  objects += o.objects;
  predictions += o.predictions;
  matches += o.matches;
  misses += o.misses;
  false_positives += o.false_positives;
  switches += o.switches;
  fragmentations += o.fragmentations;
  distance += o.distance;
  unique_objects += o.unique_objects;
  mostly_tracked += o.mostly_tracked;
  partially_tracked += o.partially_tracked;
  mostly_lost += o.mostly_lost;
  id_true_positives += o.id_true_positives;
  id_false_positives += o.id_false_positives;
  id_false_negatives += o.id_false_negatives;
  return *this;
}

MotCounts mot_counts(const std::vector<MotRecord>& truth, const std::vector<MotRecord>& output,
                     double min_iou) {
  const auto truth_frames = by_frame(truth), output_frames = by_frame(output);
  const std::set<int> frames = frames_of(truth_frames, output_frames);
  MotCounts c;
  IdentityCounts ic;
  std::map<int, int> matched_to;            // truth id → its last output id
  std::map<int, std::vector<char>> tracked; // truth id → matched, frame by frame
  const FrameBoxes none;
  for (const int f : frames) {
    const auto t = truth_frames.find(f), o = output_frames.find(f);
    const FrameBoxes& gt = t == truth_frames.end() ? none : t->second;
    const FrameBoxes& hy = o == output_frames.end() ? none : o->second;
    const int no = int(gt.ids.size()), nh = int(hy.ids.size());
    ++c.frames;
    c.objects += no;
    c.predictions += nh;
    // Distances 1 − IoU; NaN where the pair may not match.
    std::vector<double> d(size_t(no) * nh, std::numeric_limits<double>::quiet_NaN());
    for (int i = 0; i < no; ++i)
      for (int j = 0; j < nh; ++j)
        if (const double v = iou(gt.boxes[i], hy.boxes[j]); v >= min_iou) {
          d[size_t(i) * nh + j] = 1 - v;
          ++ic.shared[{gt.ids[i], hy.ids[j]}];
        }
    for (int i = 0; i < no; ++i)
      ++ic.truth_frames[gt.ids[i]];
    for (int j = 0; j < nh; ++j)
      ++ic.output_frames[hy.ids[j]];
    std::vector<int> match(no, -1);
    std::vector<char> taken(nh, 0);
    // The matches of the last frame that still may match are kept.
    for (int i = 0; i < no; ++i) {
      const auto last = matched_to.find(gt.ids[i]);
      if (last == matched_to.end())
        continue;
      for (int j = 0; j < nh; ++j)
        if (!taken[j] && hy.ids[j] == last->second) {
          if (std::isfinite(d[size_t(i) * nh + j])) {
            match[i] = j;
            taken[j] = 1;
          }
          break;
        }
    }
    // The rest by the Hungarian method.
    std::vector<double> rest = d;
    for (int i = 0; i < no; ++i)
      for (int j = 0; j < nh; ++j)
        if (match[i] >= 0 || taken[j])
          rest[size_t(i) * nh + j] = std::numeric_limits<double>::quiet_NaN();
    const std::vector<int> assigned = min_cost_assignment(rest, no, nh);
    for (int i = 0; i < no; ++i) {
      if (match[i] >= 0 || assigned[i] < 0)
        continue;
      const int j = assigned[i];
      const auto last = matched_to.find(gt.ids[i]);
      if (last != matched_to.end() && last->second != hy.ids[j])
        ++c.switches;
      match[i] = j;
      taken[j] = 1;
    }
    for (int i = 0; i < no; ++i) {
      tracked[gt.ids[i]].push_back(match[i] >= 0);
      if (match[i] < 0) {
        ++c.misses;
        continue;
      }
      ++c.matches;
      c.distance += d[size_t(i) * nh + match[i]];
      matched_to[gt.ids[i]] = hy.ids[match[i]];
    }
    for (int j = 0; j < nh; ++j)
      c.false_positives += taken[j] ? 0 : 1;
  }
  for (const auto& [id, states] : tracked) {
    long on = 0;
    for (const char s : states)
      on += s;
    const double ratio = double(on) / double(states.size());
    c.mostly_tracked += ratio >= 0.8;
    c.mostly_lost += ratio < 0.2;
    c.partially_tracked += ratio >= 0.2 && ratio < 0.8;
    // Fragmentations: a tracked span broken, between its first and last
    // tracked frames.
    for (size_t k = 1; k < states.size(); ++k)
      if (states[k - 1] && !states[k]) {
        bool again = false;
        for (size_t m = k + 1; m < states.size() && !again; ++m)
          again = states[m];
        c.fragmentations += again;
      }
  }
  c.unique_objects = int(tracked.size());
  add_identity_counts(c, ic);
  c.id_true_positives = c.objects - c.id_false_negatives;
  return c;
}

MotSummary mot_summary(const MotCounts& c) {
  const auto ratio = [](double a, double b) { return b > 0 ? a / b : 0.0; };
  MotSummary s;
  s.counts = c;
  s.mota = 1 - ratio(double(c.misses + c.switches + c.false_positives), double(c.objects));
  s.motp = ratio(c.distance, double(c.matches));
  s.recall = ratio(double(c.matches), double(c.objects));
  s.precision = ratio(double(c.matches), double(c.matches + c.false_positives));
  s.idp = ratio(double(c.id_true_positives), double(c.id_true_positives + c.id_false_positives));
  s.idr = ratio(double(c.id_true_positives), double(c.id_true_positives + c.id_false_negatives));
  s.idf1 = ratio(2.0 * double(c.id_true_positives), double(c.objects + c.predictions));
  return s;
}

HotaCounts& HotaCounts::operator+=(const HotaCounts& o) {
  for (int a = 0; a < kThresholds; ++a) {
    tp[a] += o.tp[a];
    fn[a] += o.fn[a];
    fp[a] += o.fp[a];
    ass_a_sum[a] += o.ass_a_sum[a];
    loc_a_sum[a] += o.loc_a_sum[a];
  }
  return *this;
}

HotaCounts hota_counts(const std::vector<MotRecord>& truth, const std::vector<MotRecord>& output) {
  const auto truth_frames = by_frame(truth), output_frames = by_frame(output);
  const std::set<int> frames = frames_of(truth_frames, output_frames);
  // Dense indices of the ids.
  std::map<int, int> gi, ti;
  for (const MotRecord& r : truth)
    gi.emplace(r.id, int(gi.size()));
  for (const MotRecord& r : output)
    ti.emplace(r.id, int(ti.size()));
  const int ng = int(gi.size()), nt = int(ti.size());
  const FrameBoxes none;
  const auto frame_of = [&](const std::map<int, FrameBoxes>& m, int f) -> const FrameBoxes& {
    const auto it = m.find(f);
    return it == m.end() ? none : it->second;
  };
  const auto similarity = [](const FrameBoxes& g, const FrameBoxes& t) {
    std::vector<double> s(g.ids.size() * t.ids.size());
    for (size_t i = 0; i < g.ids.size(); ++i)
      for (size_t j = 0; j < t.ids.size(); ++j)
        s[i * t.ids.size() + j] = iou(g.boxes[i], t.boxes[j]);
    return s;
  };
  // The global alignment score of each (truth, output) pair of ids.
  std::vector<double> potential(size_t(ng) * nt, 0), gt_count(ng, 0), tr_count(nt, 0);
  for (const int f : frames) {
    const FrameBoxes &g = frame_of(truth_frames, f), &t = frame_of(output_frames, f);
    const size_t n = g.ids.size(), m = t.ids.size();
    const std::vector<double> s = similarity(g, t);
    std::vector<double> row(n, 0), col(m, 0);
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < m; ++j)
        row[i] += s[i * m + j], col[j] += s[i * m + j];
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < m; ++j) {
        const double denom = row[i] + col[j] - s[i * m + j];
        if (denom > std::numeric_limits<double>::epsilon())
          potential[size_t(gi[g.ids[i]]) * nt + ti[t.ids[j]]] += s[i * m + j] / denom;
      }
    for (const int id : g.ids)
      ++gt_count[gi[id]];
    for (const int id : t.ids)
      ++tr_count[ti[id]];
  }
  std::vector<double> alignment(potential.size(), 0);
  for (int a = 0; a < ng; ++a)
    for (int b = 0; b < nt; ++b) {
      const size_t k = size_t(a) * nt + b;
      alignment[k] = potential[k] / (gt_count[a] + tr_count[b] - potential[k]);
    }
  HotaCounts h;
  std::vector<std::vector<double>> matches(HotaCounts::kThresholds,
                                           std::vector<double>(size_t(ng) * nt, 0));
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  for (const int f : frames) {
    const FrameBoxes &g = frame_of(truth_frames, f), &t = frame_of(output_frames, f);
    const int n = int(g.ids.size()), m = int(t.ids.size());
    if (n == 0 || m == 0) {
      for (int a = 0; a < HotaCounts::kThresholds; ++a)
        h.fp[a] += m, h.fn[a] += n;
      continue;
    }
    const std::vector<double> s = similarity(g, t);
    std::vector<double> cost(size_t(n) * m);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j)
        cost[size_t(i) * m + j] =
            -alignment[size_t(gi[g.ids[i]]) * nt + ti[t.ids[j]]] * s[size_t(i) * m + j];
    const std::vector<int> pair = min_cost_assignment(cost, n, m);
    for (int a = 0; a < HotaCounts::kThresholds; ++a) {
      const double alpha = 0.05 * (a + 1);
      int matched = 0;
      for (int i = 0; i < n; ++i) {
        if (pair[i] < 0 || s[size_t(i) * m + pair[i]] < alpha - kEps)
          continue;
        ++matched;
        h.loc_a_sum[a] += s[size_t(i) * m + pair[i]];
        ++matches[a][size_t(gi[g.ids[i]]) * nt + ti[t.ids[pair[i]]]];
      }
      h.tp[a] += matched;
      h.fn[a] += n - matched;
      h.fp[a] += m - matched;
    }
  }
  for (int a = 0; a < HotaCounts::kThresholds; ++a)
    for (int x = 0; x < ng; ++x)
      for (int y = 0; y < nt; ++y) {
        const double c = matches[a][size_t(x) * nt + y];
        if (c > 0)
          h.ass_a_sum[a] += c * c / std::max(1.0, gt_count[x] + tr_count[y] - c);
      }
  return h;
}

HotaSummary hota_summary(const HotaCounts& c) {
  HotaSummary s;
  for (int a = 0; a < HotaCounts::kThresholds; ++a) {
    const double det_a = c.tp[a] / std::max(1.0, c.tp[a] + c.fn[a] + c.fp[a]);
    const double ass_a = c.ass_a_sum[a] / std::max(1.0, c.tp[a]);
    const double loc_a = std::max(1e-10, c.loc_a_sum[a]) / std::max(1e-10, c.tp[a]);
    s.det_a += det_a / HotaCounts::kThresholds;
    s.ass_a += ass_a / HotaCounts::kThresholds;
    s.loc_a += loc_a / HotaCounts::kThresholds;
    s.hota += std::sqrt(det_a * ass_a) / HotaCounts::kThresholds;
  }
  return s;
}

} // namespace motiontrack::eval

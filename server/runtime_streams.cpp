#include "server/runtime_streams.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "net/limits.h"
#include "server/config.h"

namespace motiontrack {

namespace {

namespace fs = std::filesystem;

// max_streams (4096) entries of kMaxStreamSpecLength, with room to spare.
constexpr std::uintmax_t kMaxStateFileBytes = 64u << 20;

// The whole of `text` to `path`, durably: written to a temporary file,
// flushed to disk, renamed over `path`, and the folder flushed too.
void write_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  const auto fail = [&](const std::string& what) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw std::runtime_error("state file " + net::printable(path, 300) + ": " + what + ": " + why);
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    fail("cannot create " + net::printable(tmp, 300));
  for (size_t done = 0; done < text.size();) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR)
      continue;
    if (n <= 0) {
      ::close(fd);
      fail("cannot write");
    }
    done += size_t(n);
  }
  if (::fsync(fd) != 0) {
    ::close(fd);
    fail("cannot flush");
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0)
    fail("cannot rename the new file into place");
  const std::string dir = fs::path(path).parent_path().empty()
                              ? std::string(".")
                              : fs::path(path).parent_path().string();
  if (const int d = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); d >= 0) {
    ::fsync(d); // the rename itself on disk; best effort where a folder cannot be flushed
    ::close(d);
  }
}

} // namespace

RuntimeStreams::RuntimeStreams(std::string path, std::string base_dir)
    : path_(std::move(path)), base_dir_(std::move(base_dir)) {
  std::error_code ec;
  if (!fs::exists(path_, ec))
    return;
  const std::string name = net::printable(path_, 300);
  const std::uintmax_t size = fs::file_size(path_, ec);
  if (ec || size > kMaxStateFileBytes)
    throw ConfigError(name + ": " +
                      (ec ? "cannot read the state file: " + ec.message()
                          : "the state file is " + std::to_string(size) + " bytes, more than " +
                                std::to_string(kMaxStateFileBytes)));
  std::ifstream in(path_, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in)
    throw ConfigError(name + ": cannot read the state file");
  const YAML::Node root = read_yaml(text.str(), name);
  if (!root || root.IsNull())
    return; // an empty file: nothing changed
  YamlSection top(root, "", name);
  for (const std::string key : {"removed", "added"}) {
    const YAML::Node list = top.child(key);
    if (!list)
      continue;
    if (!list.IsSequence())
      top.fail(list, key, "expected a list");
    for (size_t i = 0; i < list.size(); ++i) {
      const YAML::Node& item = list[i];
      const std::string entry = key + "[" + std::to_string(i) + "]";
      const std::string at = yaml_where(name, item.Mark()) + ": " + entry;
      if (!item.IsScalar())
        throw ConfigError(at + ": expected a string");
      if (key == "removed") {
        if (const std::string why = net::text_problem(item.Scalar(), net::kMaxStreamIdLength);
            !why.empty())
          throw ConfigError(at + ": stream id " + why);
        removed_.insert(item.Scalar());
        continue;
      }
      if (const std::string why = net::spec_problem(item.Scalar()); !why.empty())
        throw ConfigError(at + ": the entry " + why);
      // Read by the config's rules, as it was when it was added.
      const StreamParams sp = parse_stream_entry(item.Scalar(), at, base_dir_);
      if (!spec_of(sp.id).empty())
        throw ConfigError(at + ": stream '" + sp.id + "' is added twice");
      added_.emplace_back(sp.id, item.Scalar());
    }
  }
  top.finish();
}

std::vector<StreamParams> RuntimeStreams::apply(const std::vector<StreamParams>& configured) const {
  std::vector<StreamParams> out;
  for (const StreamParams& s : configured) {
    if (removed_.count(s.id))
      continue;
    if (!spec_of(s.id).empty())
      throw ConfigError(net::printable(path_, 300) + ": adds stream '" + s.id +
                        "', which the config has too (edited since?): remove it from one of "
                        "them");
    out.push_back(s);
  }
  for (const auto& [id, spec] : added_)
    out.push_back(parse_stream_entry(spec, net::printable(path_, 300), base_dir_));
  return out;
}

std::string RuntimeStreams::spec_of(const std::string& id) const {
  for (const auto& [i, spec] : added_)
    if (i == id)
      return spec;
  return {};
}

void RuntimeStreams::added(const std::string& id, const std::string& spec) {
  const auto before = added_;
  added_.emplace_back(id, spec);
  try {
    save();
  } catch (...) {
    added_ = before;
    throw;
  }
}

void RuntimeStreams::removed(const std::string& id) {
  const auto before_added = added_;
  const auto before_removed = removed_;
  bool was_added = false;
  for (auto it = added_.begin(); it != added_.end(); ++it)
    if (it->first == id) {
      added_.erase(it);
      was_added = true;
      break;
    }
  if (!was_added)
    removed_.insert(id); // a configured stream: left out at the next start
  try {
    save();
  } catch (...) {
    added_ = before_added;
    removed_ = before_removed;
    throw;
  }
}

void RuntimeStreams::save() const {
  YAML::Emitter out;
  out << YAML::Comment("Written by motiontrack-server: the cameras added (add-stream) and the "
                       "configured ones removed (remove-stream) at runtime. Read at start, after "
                       "the config.");
  out << YAML::BeginMap;
  out << YAML::Key << "removed" << YAML::Value << YAML::BeginSeq;
  for (const auto& id : removed_)
    out << YAML::DoubleQuoted << id;
  out << YAML::EndSeq;
  // Each entry as the text it was added with, quoted (every byte kept).
  out << YAML::Key << "added" << YAML::Value << YAML::BeginSeq;
  for (const auto& [id, spec] : added_)
    out << YAML::DoubleQuoted << spec;
  out << YAML::EndSeq << YAML::EndMap;
  write_atomically(path_, std::string(out.c_str()) + "\n");
}

} // namespace motiontrack

// The cameras added and removed at runtime (add-stream, remove-stream),
// kept across a restart in a state file next to the config
// (server.state_file). The config stays the operator's own file, never
// rewritten; the state file says what changed since: the config's streams
// removed, and the streams added (each as the YAML entry it was added
// with, so it is read again by the config's own rules).
//
// The file is written whole to a temporary file beside it, flushed to
// disk, and renamed over the old one: a crash or a full disk leaves the
// old file or the new one, never half of one.
//
// Threading: one caller at a time (the command server's thread; the
// constructor and apply() before it starts).
#pragma once

#include <set>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/live/live_types.h"

namespace motiontrack {

class RuntimeStreams {
public:
  // Reads the state file when there is one; a broken one is refused with a
  // ConfigError naming the file, the entry and the key, as a config is.
  // base_dir: what a relative path in an added entry is relative to.
  RuntimeStreams(std::string path, std::string base_dir);

  // The configured streams with the state applied: the removed ones left
  // out, the added ones after the rest, in the order they were added.
  // Throws ConfigError when an added id is also a configured stream the
  // state does not remove (the config was edited since).
  std::vector<StreamParams> apply(const std::vector<StreamParams>& configured) const;

  // After the pipeline took the change: the file rewritten. Throws
  // std::runtime_error naming the file when it cannot be written.
  void added(const std::string& id, const std::string& spec);
  void removed(const std::string& id);

  const std::string& path() const { return path_; }
  // True when the state changes anything (a stream added or removed).
  bool changes() const { return !added_.empty() || !removed_.empty(); }
  // The YAML entry a stream was added with ("" for a configured one).
  std::string spec_of(const std::string& id) const;

private:
  void save() const;

  std::string path_, base_dir_;
  std::vector<std::pair<std::string, std::string>> added_; // id, entry (YAML)
  std::set<std::string> removed_;                          // configured ids removed
};

} // namespace motiontrack

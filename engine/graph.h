// Text graph of commits in lanes as `git log --graph` draws them: `skl log --graph` and the workbench's History.
#pragma once

#include <string>
#include <vector>

namespace skl::engine {

struct GraphNode {
  std::string oid;
  std::vector<std::string> parents;
};

// Incremental: call next() once per commit, newest first. It returns the prefix for the commit's
// own line, fills `before` with lines joining lanes that end at this commit ("|/") and `after`
// with lines opening lanes for its other parents ("|\").
class GraphDrawer {
 public:
  std::string next(const GraphNode& node, std::vector<std::string>& before, std::vector<std::string>& after);
  // Prefix for continuation lines (body text) of the last commit.
  std::string padding() const;

 private:
  std::vector<std::string> m_lanes;  // oid each lane waits for
};

}  // namespace skl::engine

#include "engine/graph.h"

#include <algorithm>

namespace skl::engine {

std::string GraphDrawer::next(const GraphNode& node, std::vector<std::string>& before, std::vector<std::string>& after) {
  before.clear();
  after.clear();
  auto it = std::find(m_lanes.begin(), m_lanes.end(), node.oid);
  size_t col;
  if (it == m_lanes.end()) {
    m_lanes.push_back(node.oid);
    col = m_lanes.size() - 1;
  } else {
    col = static_cast<size_t>(it - m_lanes.begin());
  }
  // Several lanes waiting for this commit: they join into its lane before it is drawn.
  for (size_t d = m_lanes.size(); d-- > 0;) {
    if (d == col || m_lanes[d] != node.oid) continue;
    std::string join;
    for (size_t i = 0; i < d; ++i) join += (i + 1 == d ? "|/" : "| ");
    for (size_t i = d + 1; i < m_lanes.size(); ++i) join += " /";
    before.push_back(join);
    m_lanes.erase(m_lanes.begin() + static_cast<long>(d));
    if (d < col) --col;
  }
  std::string line;
  for (size_t i = 0; i < m_lanes.size(); ++i) line += (i == col ? "* " : "| ");

  if (node.parents.empty()) {
    m_lanes.erase(m_lanes.begin() + static_cast<long>(col));
  } else {
    m_lanes[col] = node.parents[0];
    size_t insert_at = col + 1;
    for (size_t p = 1; p < node.parents.size(); ++p) {
      if (std::find(m_lanes.begin(), m_lanes.end(), node.parents[p]) != m_lanes.end()) continue;
      m_lanes.insert(m_lanes.begin() + static_cast<long>(insert_at), node.parents[p]);
      std::string fork;
      for (size_t i = 0; i < insert_at; ++i) fork += (i + 1 == insert_at ? "|\\" : "| ");
      for (size_t i = insert_at + 1; i < m_lanes.size(); ++i) fork += " \\";
      after.push_back(fork);
      ++insert_at;
    }
  }
  return line;
}

std::string GraphDrawer::padding() const {
  std::string pad;
  for (size_t i = 0; i < m_lanes.size(); ++i) pad += "| ";
  return pad;
}

}  // namespace skl::engine

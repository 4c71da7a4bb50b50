#include "cli/graph.h"

#include <algorithm>

namespace skl::cli {

std::string GraphDrawer::next(const GraphNode& node, std::vector<std::string>& after) {
  after.clear();
  auto it = std::find(m_lanes.begin(), m_lanes.end(), node.oid);
  size_t col;
  if (it == m_lanes.end()) {
    m_lanes.push_back(node.oid);
    col = m_lanes.size() - 1;
  } else {
    col = static_cast<size_t>(it - m_lanes.begin());
  }
  std::string line;
  for (size_t i = 0; i < m_lanes.size(); ++i) line += (i == col ? "* " : "| ");

  // Several lanes waiting for this commit: they join here.
  std::vector<size_t> dups;
  for (size_t i = 0; i < m_lanes.size(); ++i)
    if (i != col && m_lanes[i] == node.oid) dups.push_back(i);
  for (auto d = dups.rbegin(); d != dups.rend(); ++d) {
    std::string join;
    for (size_t i = 0; i < m_lanes.size(); ++i) join += (i == *d ? "/ " : "| ");
    after.push_back(join);
    m_lanes.erase(m_lanes.begin() + static_cast<long>(*d));
    if (*d < col) --col;
  }

  if (node.parents.empty()) {
    m_lanes.erase(m_lanes.begin() + static_cast<long>(col));
  } else {
    m_lanes[col] = node.parents[0];
    size_t insert_at = col + 1;
    for (size_t p = 1; p < node.parents.size(); ++p) {
      if (std::find(m_lanes.begin(), m_lanes.end(), node.parents[p]) != m_lanes.end()) continue;
      m_lanes.insert(m_lanes.begin() + static_cast<long>(insert_at), node.parents[p]);
      std::string fork;
      for (size_t i = 0; i < m_lanes.size(); ++i) fork += (i == insert_at ? "\\ " : "| ");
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

}  // namespace skl::cli

// skl test --shard I/N: the split balances recorded durations, covers every task exactly once,
// and is the same wherever it is computed.
#include "engine/testing.h"

#include <gtest/gtest.h>

#include <numeric>

namespace skl::engine {
namespace {

std::vector<double> loads(const std::vector<int>& plan, const std::vector<std::string>& ids,
                          const std::map<std::string, double>& ms, int shards) {
  std::vector<double> l(static_cast<size_t>(shards), 0);
  for (size_t i = 0; i < ids.size(); ++i) l[static_cast<size_t>(plan[i])] += ms.count(ids[i]) ? ms.at(ids[i]) : 0;
  return l;
}

TEST(ShardPlan, BalancesDurationsNotCounts) {
  // Two long tasks and eight short ones: round-robin by id would put both long ones in shard 1.
  std::vector<std::string> ids;
  std::map<std::string, double> ms;
  for (int i = 0; i < 10; ++i) {
    ids.push_back("tk-" + std::to_string(i));
    ms[ids.back()] = i % 2 == 0 && i < 4 ? 9000 : 1000;  // tk-0 and tk-2 take 9 s
  }
  std::vector<int> plan = shard_plan(ids, ms, 2);
  ASSERT_EQ(plan.size(), ids.size());
  EXPECT_NE(plan[0], plan[2]) << "the two long tasks go to different shards";
  auto l = loads(plan, ids, ms, 2);
  EXPECT_EQ(l[0] + l[1], 26000);
  EXPECT_EQ(l[0], 13000);
  EXPECT_EQ(l[1], 13000);
  // Every task in exactly one shard of three, and the same plan when computed again.
  std::vector<int> three = shard_plan(ids, ms, 3);
  for (int s : three) EXPECT_TRUE(s >= 0 && s < 3);
  EXPECT_EQ(three, shard_plan(ids, ms, 3));
  auto l3 = loads(three, ids, ms, 3);
  EXPECT_LE(*std::max_element(l3.begin(), l3.end()) - *std::min_element(l3.begin(), l3.end()), 9000);
}

TEST(ShardPlan, TasksNeverTimedCountAsTheMedianAndNothingIsLeftOut) {
  std::vector<std::string> ids = {"tk-a", "tk-b", "tk-c", "tk-d", "tk-e"};
  std::map<std::string, double> ms = {{"tk-a", 100}, {"tk-b", 300}, {"tk-c", 200}};  // d and e: 200 each
  std::vector<int> plan = shard_plan(ids, ms, 2);
  int in0 = static_cast<int>(std::count(plan.begin(), plan.end(), 0)), in1 = static_cast<int>(std::count(plan.begin(), plan.end(), 1));
  EXPECT_EQ(in0 + in1, 5);
  EXPECT_GE(in0, 2);
  EXPECT_GE(in1, 2);
  // No durations at all: counts, balanced.
  std::vector<int> none = shard_plan(ids, {}, 2);
  EXPECT_EQ(std::count(none.begin(), none.end(), 0), 3);
  EXPECT_EQ(std::count(none.begin(), none.end(), 1), 2);
  EXPECT_EQ(shard_plan(ids, ms, 1), std::vector<int>(5, 0));
  EXPECT_TRUE(shard_plan({}, ms, 4).empty());
}

}  // namespace
}  // namespace skl::engine

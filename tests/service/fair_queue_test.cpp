// FairQueue (server/fair_queue.h): round robin across clients, FIFO within
// one, a hard capacity, and close() releasing blocked workers.
#include <gtest/gtest.h>

#include <thread>

#include "fair_queue.h"

namespace {

using Queue = ase::server::FairQueue<int>;

TEST(FairQueue, ServesClientsInTurnAndEachClientInOrder) {
  Queue q(100);
  for (int j = 0; j < 5; ++j) ASSERT_TRUE(q.push("flood", 100 + j));
  ASSERT_TRUE(q.push("alice", 1));
  ASSERT_TRUE(q.push("bob", 2));
  ASSERT_TRUE(q.push("alice", 3));
  // flood queued five first, but alice and bob are served in between.
  const std::vector<int> expected{100, 1, 2, 101, 3, 102, 103, 104};
  for (int e : expected) {
    auto v = q.pop();
    ASSERT_TRUE(v.has_value());
    EXPECT_EQ(*v, e);
  }
  EXPECT_EQ(q.size(), 0u);
}

// A study keeps one point queued behind the running one; an analyst who
// arrives then is served next, not after that point (least recently served
// first). Plain round robin would serve the study's point first.
TEST(FairQueue, AClientWhoArrivesGoesAheadOfOneJustServed) {
  Queue q(100);
  ASSERT_TRUE(q.push("study", 1));
  ASSERT_TRUE(q.push("study", 2));
  EXPECT_EQ(q.pop(), 1);  // running; 2 waits (the lookahead)
  ASSERT_TRUE(q.push("bob", 10));
  EXPECT_EQ(q.pop(), 10);
  // bob was served after the study: now it goes behind it, and the two
  // busy clients alternate.
  ASSERT_TRUE(q.push("bob", 11));
  ASSERT_TRUE(q.push("bob", 12));
  ASSERT_TRUE(q.push("study", 3));
  for (int e : {2, 11, 3, 12}) EXPECT_EQ(q.pop(), e);
  EXPECT_EQ(q.size(), 0u);
}

TEST(FairQueue, RefusesBeyondCapacityAndAfterClose) {
  Queue q(2);
  EXPECT_TRUE(q.push("a", 1));
  EXPECT_TRUE(q.push("b", 2));
  EXPECT_FALSE(q.push("c", 3));
  EXPECT_EQ(q.size(), 2u);
  EXPECT_EQ(q.drain().size(), 2u);
  EXPECT_EQ(q.size(), 0u);
  q.close();
  EXPECT_FALSE(q.push("a", 4));
}

TEST(FairQueue, CloseReleasesABlockedWorker) {
  Queue q(4);
  std::optional<int> got = 7;
  std::thread worker([&] { got = q.pop(); });
  q.close();
  worker.join();
  EXPECT_FALSE(got.has_value());
}

}  // namespace

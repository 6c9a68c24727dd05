// The SubmitResiduals message allocator (src/arena_messages.hpp): each call's messages on an
// arena, a released holder reused with fresh messages, calls at once on holders of their own.
#include "arena_messages.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "clearcert/v1/calibration.pb.h"

namespace clearcert::calibration {
namespace {

using Messages = ArenaMessages<v1::SubmitResidualsRequest, v1::SubmitResidualsResponse>;

TEST(ArenaMessages, TheMessagesOfACallLiveOnItsArena) {
  Messages allocator;
  auto* holder = allocator.AllocateMessages();
  ASSERT_NE(holder->request(), nullptr);
  ASSERT_NE(holder->response(), nullptr);
  EXPECT_NE(holder->request()->GetArena(), nullptr);
  EXPECT_EQ(holder->request()->GetArena(), holder->response()->GetArena());
  v1::ResidualRecord* r = holder->request()->add_records();
  r->set_session("DR_USA_Roundabout_FT/vehicle_tracks_000.csv.gz#1");
  EXPECT_EQ(r->GetArena(), holder->request()->GetArena());
  holder->Release();
}

TEST(ArenaMessages, AReleasedHolderComesBackWithEmptyMessages) {
  Messages allocator;
  auto* first = allocator.AllocateMessages();
  // More than the first block holds: the arena grows, and Reset keeps only that block.
  for (int i = 0; i < 5000; ++i) {
    v1::ResidualRecord* r = first->request()->add_records();
    r->set_fingerprint("a7f3dab546d09f99");
    r->set_session("DR_USA_Roundabout_FT/vehicle_tracks_" + std::to_string(i) + ".csv.gz#1");
  }
  first->response()->set_stored(5000);
  first->Release();
  auto* again = allocator.AllocateMessages();
  EXPECT_EQ(again, first);  // the same holder, from the free list
  EXPECT_EQ(again->request()->records_size(), 0);
  EXPECT_EQ(again->response()->stored(), 0u);
  again->Release();
}

TEST(ArenaMessages, CallsAtOnceGetTheirOwnHoldersAndTheKeptOnesComeBack) {
  Messages allocator(/*block_bytes=*/4096, /*kept=*/2);
  std::vector<grpc::MessageHolder<v1::SubmitResidualsRequest, v1::SubmitResidualsResponse>*> leased;
  for (int i = 0; i < 4; ++i) {
    leased.push_back(allocator.AllocateMessages());
    leased.back()->request()->add_records()->set_window(static_cast<std::uint32_t>(i));
  }
  EXPECT_EQ(std::set<void*>(leased.begin(), leased.end()).size(), 4u);
  for (auto* h : leased) h->Release();  // the first two are kept, the other two freed
  auto* a = allocator.AllocateMessages();
  auto* b = allocator.AllocateMessages();
  EXPECT_EQ(std::set<void*>({a, b}), std::set<void*>({leased[0], leased[1]}));
  EXPECT_EQ(a->request()->records_size(), 0);
  EXPECT_EQ(b->request()->records_size(), 0);
  a->Release();
  b->Release();
}

}  // namespace
}  // namespace clearcert::calibration

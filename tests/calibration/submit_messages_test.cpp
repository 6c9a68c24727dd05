// The SubmitResiduals message allocator (src/submit_messages.hpp): a released holder comes back
// cleared with its records' buffers kept, a large batch's holder is freed, calls at once get
// holders of their own; and swap_from_proto, which hands the buffers between them.
#include "submit_messages.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "wire.hpp"

namespace clearcert::calibration {
namespace {

const std::string kSession = "DR_USA_Roundabout_FT/vehicle_tracks_000.csv.gz#1";  // not SSO

v1::ResidualRecord* add_record(v1::SubmitResidualsRequest& request, std::uint32_t window) {
  v1::ResidualRecord* r = request.add_records();
  r->set_fingerprint("a7f3dab546d09f99");
  r->set_statistic("cvar0.30");
  r->set_vehicle("vehicle-1");
  r->set_session(kSession);
  r->set_window(window);
  r->set_plan_time_margin(1.5);
  r->set_site("DR_USA_Roundabout_FT");
  r->set_city("Berkeley");
  return r;
}

TEST(SubmitMessages, AReleasedHolderComesBackClearedWithItsBuffers) {
  SubmitMessages allocator;
  grpc::MessageHolder<v1::SubmitResidualsRequest, v1::SubmitResidualsResponse>* first = nullptr;
  for (int call = 0; call < 3; ++call) {
    auto* holder = allocator.AllocateMessages();
    if (call == 0) first = holder;
    EXPECT_EQ(holder, first);  // the same holder, from the free list
    ASSERT_EQ(holder->request()->records_size(), 0);
    EXPECT_EQ(holder->response()->stored(), 0u);
    // A parse into the cleared request: its record comes back with the string buffer it got
    // from the swap of the call before.
    v1::ResidualRecord* parsed = holder->request()->add_records();
    const char* before = parsed->mutable_session()->data();
    parsed->set_session(kSession);
    parsed->set_window(7);
    const std::span<ResidualRecord> records = SubmitMessages::holder_of(holder).records(1);
    const char* held = records[0].session.data();
    wire::swap_from_proto(*parsed, records[0]);
    EXPECT_EQ(records[0].session, kSession);
    EXPECT_EQ(records[0].window, 7u);
    if (call > 0) {  // the record's string has a buffer of its own (call 0's was inline)
      EXPECT_EQ(parsed->session().data(), held);
    }
    // From the third call on, both buffers are large enough: the parse made none.
    if (call == 2) {
      EXPECT_EQ(records[0].session.data(), before);
    }
    holder->response()->set_stored(1);
    holder->Release();
  }
}

TEST(SubmitMessages, TheHolderOfABatchOverTheLimitIsFreed) {
  SubmitMessages allocator(/*kept=*/8, /*kept_records=*/10);
  // Each holder marked by a record left in its buffer (addresses may repeat after a free).
  const auto mark = [](auto* holder) -> std::string& {
    return SubmitMessages::holder_of(holder).records(1)[0].session;
  };
  auto* large = allocator.AllocateMessages();
  for (std::uint32_t w = 0; w < 11; ++w) add_record(*large->request(), w);
  mark(large) = "large";
  auto* small = allocator.AllocateMessages();
  for (std::uint32_t w = 0; w < 10; ++w) add_record(*small->request(), w);
  mark(small) = "small";
  large->Release();
  small->Release();
  auto* next = allocator.AllocateMessages();
  auto* other = allocator.AllocateMessages();
  EXPECT_EQ(mark(next), "small");  // kept, and cleared
  EXPECT_EQ(next->request()->records_size(), 0);
  EXPECT_EQ(mark(other), "");  // a new holder: the large batch's was freed
  next->Release();
  other->Release();
}

TEST(SubmitMessages, CallsAtOnceGetTheirOwnHoldersAndTheKeptOnesComeBack) {
  SubmitMessages allocator(/*kept=*/2);
  std::vector<grpc::MessageHolder<v1::SubmitResidualsRequest, v1::SubmitResidualsResponse>*> leased;
  for (int i = 0; i < 4; ++i) {
    leased.push_back(allocator.AllocateMessages());
    add_record(*leased.back()->request(), static_cast<std::uint32_t>(i));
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

// The clearcert types as registered with DDS: fastddsgen's type support, with decoding that
// cannot throw.
//
// fastddsgen's deserialize catches only a payload that is too short. Any other decoding error
// of Fast CDR — an encapsulation kind other than CDR (a single byte), a boolean byte other
// than 0 or 1 — throws out of it, into the DDS reader's thread, so one malformed sample from
// any participant on the domain would end the process. Registered through SafeDecoding, such
// a sample is a failed deserialization: the reader drops it, the service keeps serving.
#pragma once

#include <fastcdr/exceptions/Exception.h>
#include <fastdds/rtps/common/SerializedPayload.h>

namespace clearcert::evaluator {

template <typename GeneratedPubSubType>
class SafeDecoding : public GeneratedPubSubType {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return GeneratedPubSubType::deserialize(payload, data);
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;
    }
  }
};

}  // namespace clearcert::evaluator

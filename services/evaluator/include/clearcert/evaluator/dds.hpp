// A Fast DDS participant with the clearcert topics, built from the XML QoS profiles
// (deploy/qos/clearcert.xml) and, when enabled, the DDS Security plugins. Both the evaluator
// and planners (the replay planner, tests, benchmarks) use it, so the two sides always agree
// on topic names, types and profiles.
#pragma once

#include <chrono>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "clearcert/evaluator/config.hpp"

namespace clearcert::evaluator {

inline constexpr const char* kQueryTopic = "clearcert/v2/query";
inline constexpr const char* kCertificateTopic = "clearcert/v2/certificate";
inline constexpr const char* kOutcomeTopic = "clearcert/v2/outcome";
inline constexpr const char* kResidualTopic = "clearcert/v2/residual";

// Endpoint profiles in the XML file: "clearcert_<topic>_writer" / "clearcert_<topic>_reader"
// for topic ∈ {query, certificate, outcome, residual}.
std::string writer_profile(const std::string& topic_short_name);
std::string reader_profile(const std::string& topic_short_name);

// A DDS domain id Fast DDS can use, [0, 232]; else InvalidArgument(field, …). Fast DDS ends
// the process itself, with no message of ours, for one whose ports overflow.
void validate_domain_id(int domain_id, const std::string& field);

// The profile names one Fast DDS XML file defines, read from that file alone (tinyxml2, which
// Fast DDS parses with too; reading registers nothing in Fast DDS). The factory's registry is
// process-global: it holds every profile any file loaded before, so asking it says nothing
// about this file.
struct QosFileProfiles {
  std::set<std::string> participants;
  std::set<std::string> writers;  // <data_writer>
  std::set<std::string> readers;  // <data_reader>
};
// nullopt for a file that is not well-formed XML.
std::optional<QosFileProfiles> read_qos_profiles(const std::filesystem::path& qos_file);

// Checks that the Fast DDS XML profiles of `qos_file` itself hold the participant profile
// `profile`: InvalidArgument(qos_field, …) for a file Fast DDS cannot parse,
// InvalidArgument(profile_field, …) for a profile it does not hold. What DdsParticipant would
// fail on later, found while the configuration is checked.
void check_participant_profile(const std::filesystem::path& qos_file, const std::string& profile,
                               const std::string& qos_field, const std::string& profile_field);

// Security enabled with the bundle deploy/dds-security/make-pki.sh writes for the participant
// `name` into `dir` = OUT/<name> (<name>_cert.pem, <name>_key.pem, <name>_permissions.p7s and
// the CAs' certificates and governance; the CA keys stay in OUT/ca).
SecuritySettings make_pki_identity(const std::filesystem::path& dir, const std::string& name);

class DdsParticipant {
 public:
  // Throws std::runtime_error when the profiles or the security files cannot be loaded.
  DdsParticipant(const DdsSettings& settings, const std::string& name);
  ~DdsParticipant();
  DdsParticipant(const DdsParticipant&) = delete;
  DdsParticipant& operator=(const DdsParticipant&) = delete;

  // Registers the four clearcert types and creates their topics.
  void register_clearcert_topics();

  // `short_name` ∈ {query, certificate, outcome, residual}. An endpoint profile that the QoS
  // file does not hold is InvalidArgument("qos_file", …), even when another file loaded into
  // this process defined it.
  eprosima::fastdds::dds::DataWriter* writer(const std::string& short_name);
  eprosima::fastdds::dds::DataReader* reader(const std::string& short_name,
                                             eprosima::fastdds::dds::DataReaderListener* listener);

  // Deletes a reader made by reader(): its listener is not called any more.
  void remove_reader(eprosima::fastdds::dds::DataReader* reader);

  eprosima::fastdds::dds::DomainParticipant* participant() { return participant_; }

 private:
  eprosima::fastdds::dds::Topic* topic(const std::string& short_name);
  void require_profile(const std::string& profile, bool found) const;

  std::string name_;
  std::filesystem::path qos_file_;
  QosFileProfiles profiles_;  // of qos_file_ (empty when it is not set)
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
};

// Whether `reader` reads `topic` (one of the k*Topic names above). Listeners dispatch on
// this, never on a DataReader* they stored: a TRANSIENT_LOCAL reader can be handed its first
// samples, and call its listener, before the call that creates it has returned.
bool reads_topic(const eprosima::fastdds::dds::DataReader* reader, const char* topic);

// Waits until `writer` has at least `count` matched readers; false on timeout.
bool wait_for_readers(eprosima::fastdds::dds::DataWriter* writer, std::size_t count,
                      std::chrono::milliseconds timeout);
// Waits until `reader` has at least `count` matched writers; false on timeout.
bool wait_for_writers(eprosima::fastdds::dds::DataReader* reader, std::size_t count,
                      std::chrono::milliseconds timeout);

}  // namespace clearcert::evaluator

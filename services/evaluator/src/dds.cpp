#include "clearcert/evaluator/dds.hpp"

#include <fastdds/rtps/common/Property.h>
#include <tinyxml2.h>

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <thread>

#include "clearcert/error.hpp"
#include "clearcert/evaluator/type_support.hpp"
#include "clearcert/v2/certificatePubSubTypes.h"
#include "clearcert/v2/outcomePubSubTypes.h"
#include "clearcert/v2/queryPubSubTypes.h"
#include "clearcert/v2/residualPubSubTypes.h"

namespace clearcert::evaluator {
namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// The profile names under `element`: <participant>, <data_writer> (or the older <publisher>) and
// <data_reader> (or <subscriber>) elements with a profile_name, wherever they nest.
void add_profile_names(const tinyxml2::XMLElement& element, QosFileProfiles& out) {
  if (const char* name = element.Attribute("profile_name")) {
    const std::string_view tag = element.Name();
    if (tag == "participant") out.participants.insert(name);
    if (tag == "data_writer" || tag == "publisher") out.writers.insert(name);
    if (tag == "data_reader" || tag == "subscriber") out.readers.insert(name);
  }
  for (auto* child = element.FirstChildElement(); child; child = child->NextSiblingElement()) {
    add_profile_names(*child, out);
  }
}

// Loads `qos_file` into Fast DDS's factory: false when Fast DDS cannot parse it. The factory
// remembers a file it has loaded and does not parse it again, so loading it twice (at the
// configuration check and at start) registers its transports once.
bool load_into_factory(const std::filesystem::path& qos_file) {
  return dds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(qos_file.string()) ==
         ReturnCode_t::RETCODE_OK;
}

// A TypeSupport of SafeDecoding over `PubSubType`. TypeSupport's only constructor takes a raw
// pointer, whose ownership it takes: the object is made owned and handed over.
template <typename PubSubType>
dds::TypeSupport safe_type_support() {
  return dds::TypeSupport(std::make_unique<SafeDecoding<PubSubType>>().release());
}

const std::map<std::string, std::string>& topic_names() {
  static const std::map<std::string, std::string> names{{"query", kQueryTopic},
                                                        {"certificate", kCertificateTopic},
                                                        {"outcome", kOutcomeTopic},
                                                        {"residual", kResidualTopic}};
  return names;
}

void add_property(dds::DomainParticipantQos& qos, const std::string& name,
                  const std::string& value) {
  qos.properties().properties().emplace_back(name, value);
}

std::string file_uri(const std::filesystem::path& p) {
  if (!std::filesystem::exists(p)) {
    throw std::runtime_error("DDS security file not found: " + p.string());
  }
  return "file://" + std::filesystem::absolute(p).string();  // file:///abs/path
}

// The builtin plugins of the DDS Security specification, as Fast DDS names them.
void enable_security(dds::DomainParticipantQos& qos, const SecuritySettings& s) {
  add_property(qos, "dds.sec.auth.plugin", "builtin.PKI-DH");
  add_property(qos, "dds.sec.auth.builtin.PKI-DH.identity_ca", file_uri(s.identity_ca));
  add_property(qos, "dds.sec.auth.builtin.PKI-DH.identity_certificate",
               file_uri(s.identity_certificate));
  add_property(qos, "dds.sec.auth.builtin.PKI-DH.private_key", file_uri(s.private_key));
  add_property(qos, "dds.sec.access.plugin", "builtin.Access-Permissions");
  add_property(qos, "dds.sec.access.builtin.Access-Permissions.permissions_ca",
               file_uri(s.permissions_ca));
  add_property(qos, "dds.sec.access.builtin.Access-Permissions.governance", file_uri(s.governance));
  add_property(qos, "dds.sec.access.builtin.Access-Permissions.permissions",
               file_uri(s.permissions));
  add_property(qos, "dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace

void validate_domain_id(int domain_id, const std::string& field) {
  require(domain_id >= 0 && domain_id <= 232, field, "must be in [0, 232]");
}

std::optional<QosFileProfiles> read_qos_profiles(const std::filesystem::path& qos_file) {
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(qos_file.c_str()) != tinyxml2::XML_SUCCESS || !doc.RootElement()) {
    return std::nullopt;
  }
  QosFileProfiles profiles;
  add_profile_names(*doc.RootElement(), profiles);
  return profiles;
}

void check_participant_profile(const std::filesystem::path& qos_file, const std::string& profile,
                               const std::string& qos_field, const std::string& profile_field) {
  const std::optional<QosFileProfiles> profiles = read_qos_profiles(qos_file);
  require(profiles.has_value() && load_into_factory(qos_file), qos_field,
          std::string("cannot load the DDS QoS profiles in ").append(qos_file.string()));
  require(profiles->participants.count(profile) != 0, profile_field,
          std::string("no participant profile '")
              .append(profile)
              .append("' in ")
              .append(qos_file.string()));
}

SecuritySettings make_pki_identity(const std::filesystem::path& dir, const std::string& name) {
  SecuritySettings s;
  s.enabled = true;
  s.identity_ca = dir / "identity_ca.pem";
  s.identity_certificate = dir / (name + "_cert.pem");
  s.private_key = dir / (name + "_key.pem");
  s.permissions_ca = dir / "permissions_ca.pem";
  s.governance = dir / "governance.p7s";
  s.permissions = dir / (name + "_permissions.p7s");
  return s;
}

std::string writer_profile(const std::string& short_name) {
  return "clearcert_" + short_name + "_writer";
}
std::string reader_profile(const std::string& short_name) {
  return "clearcert_" + short_name + "_reader";
}

DdsParticipant::DdsParticipant(const DdsSettings& settings, const std::string& name)
    : name_(name), qos_file_(settings.qos_file) {
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos qos = factory->get_default_participant_qos();
  if (!settings.qos_file.empty()) {
    std::optional<QosFileProfiles> profiles = read_qos_profiles(settings.qos_file);
    if (!profiles || !load_into_factory(settings.qos_file)) {
      throw std::runtime_error("cannot load DDS QoS profiles from " + settings.qos_file.string());
    }
    profiles_ = std::move(*profiles);
    if (profiles_.participants.count(settings.participant_profile) == 0 ||
        factory->get_participant_qos_from_profile(settings.participant_profile, qos) !=
            ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("no participant profile '" + settings.participant_profile + "' in " +
                               settings.qos_file.string());
    }
  }
  qos.name(name);
  if (settings.security.enabled) enable_security(qos, settings.security);
  participant_ = factory->create_participant(settings.domain_id, qos);
  if (participant_ == nullptr) {
    throw std::runtime_error("cannot create DDS participant '" + name + "' on domain " +
                             std::to_string(settings.domain_id) +
                             (settings.security.enabled ? " (check the security files)" : ""));
  }
  publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    throw std::runtime_error("cannot create DDS publisher/subscriber");
  }
}

DdsParticipant::~DdsParticipant() {
  if (participant_ == nullptr) return;
  participant_->delete_contained_entities();
  dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

void DdsParticipant::register_clearcert_topics() {
  const std::pair<const char*, dds::TypeSupport> types[] = {
      {"query", safe_type_support<v2::PlanningQueryPubSubType>()},
      {"certificate", safe_type_support<v2::CertificatePubSubType>()},
      {"outcome", safe_type_support<v2::OutcomePubSubType>()},
      {"residual", safe_type_support<v2::ResidualReportPubSubType>()},
  };
  for (const auto& [short_name, type] : types) {
    if (topics_.count(short_name) != 0) continue;
    dds::TypeSupport t = type;
    if (t.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error(std::string("cannot register DDS type for ") + short_name);
    }
    dds::Topic* topic = participant_->create_topic(topic_names().at(short_name), t.get_type_name(),
                                                   dds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr)
      throw std::runtime_error(std::string("cannot create topic ") + short_name);
    topics_[short_name] = topic;
  }
}

dds::Topic* DdsParticipant::topic(const std::string& short_name) {
  auto it = topics_.find(short_name);
  if (it == topics_.end()) throw std::runtime_error("unknown clearcert topic " + short_name);
  return it->second;
}

// Fast DDS logs only "Profile ... not found" and returns no entity; the file that lacks it is
// what the user has to change.
void DdsParticipant::require_profile(const std::string& profile, bool found) const {
  require(found, "qos_file",
          qos_file_.empty() ? "is not set, so there is no DDS profile '" + profile + "'"
                            : qos_file_.string() + " has no DDS profile '" + profile + "'");
}

dds::DataWriter* DdsParticipant::writer(const std::string& short_name) {
  dds::DataWriterQos qos;
  require_profile(writer_profile(short_name),
                  profiles_.writers.count(writer_profile(short_name)) != 0 &&
                      publisher_->get_datawriter_qos_from_profile(writer_profile(short_name),
                                                                  qos) == ReturnCode_t::RETCODE_OK);
  dds::DataWriter* w =
      publisher_->create_datawriter_with_profile(topic(short_name), writer_profile(short_name));
  if (w == nullptr)
    throw std::runtime_error("cannot create DDS writer " + writer_profile(short_name));
  return w;
}

dds::DataReader* DdsParticipant::reader(const std::string& short_name,
                                        dds::DataReaderListener* listener) {
  dds::DataReaderQos qos;
  require_profile(reader_profile(short_name),
                  profiles_.readers.count(reader_profile(short_name)) != 0 &&
                      subscriber_->get_datareader_qos_from_profile(
                          reader_profile(short_name), qos) == ReturnCode_t::RETCODE_OK);
  dds::DataReader* r = subscriber_->create_datareader_with_profile(
      topic(short_name), reader_profile(short_name), listener);
  if (r == nullptr)
    throw std::runtime_error("cannot create DDS reader " + reader_profile(short_name));
  return r;
}

void DdsParticipant::remove_reader(dds::DataReader* reader) {
  if (reader != nullptr) subscriber_->delete_datareader(reader);
}

namespace {
template <typename Matched>
bool wait_until(Matched matched, std::size_t count, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (matched() < count) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}
}  // namespace

bool reads_topic(const dds::DataReader* reader, const char* topic) {
  return reader->get_topicdescription()->get_name() == topic;
}

bool wait_for_readers(dds::DataWriter* writer, std::size_t count,
                      std::chrono::milliseconds timeout) {
  return wait_until(
      [writer] {
        dds::PublicationMatchedStatus s;
        writer->get_publication_matched_status(s);
        return static_cast<std::size_t>(s.current_count);
      },
      count, timeout);
}

bool wait_for_writers(dds::DataReader* reader, std::size_t count,
                      std::chrono::milliseconds timeout) {
  return wait_until(
      [reader] {
        dds::SubscriptionMatchedStatus s;
        reader->get_subscription_matched_status(s);
        return static_cast<std::size_t>(s.current_count);
      },
      count, timeout);
}

}  // namespace clearcert::evaluator

#if defined(__SANITIZE_ADDRESS__)
// Sanitizer defaults for every binary that talks DDS (they live here because every such binary
// links this file). Both findings are inside Debian's libfastrtps 2.9, not in our code:
// deleting a DataReader frees its StatisticsReaderImpl through the wrong type (ASan's
// new-delete-type-mismatch), and the PKI-DH plugin does not free the OpenSSL objects of a
// refused handshake (the security test refuses two participants). Flags given in ASAN_OPTIONS
// still win over these defaults.
extern "C" const char* __asan_default_options() { return "new_delete_type_mismatch=0"; }
extern "C" const char* __lsan_default_suppressions() { return "leak:libcrypto.so\n"; }
#endif

// SPDX-License-Identifier: Apache-2.0
#include "cfguard/dds/dds.hpp"
#include "cfguard/dds/freshness.hpp"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/ChainingTransport.h>
#include <fastdds/rtps/transport/ChainingTransportDescriptor.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include <sched.h>

#include <cerrno>
#include <cstring>
#include <limits>

#include "faultPubSubTypes.h"
#include "overridePubSubTypes.h"
#include "telemetryPubSubTypes.h"

namespace cfguard::dds {

namespace fdds = eprosima::fastdds::dds;
namespace fastrtps = eprosima::fastrtps;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

template <class T>
struct PubSub;
#define CFGUARD_PUBSUB(T)                \
    template <>                          \
    struct PubSub<msg::T> {              \
        using type = msg::T##PubSubType; \
    };
CFGUARD_PUBSUB(State)
CFGUARD_PUBSUB(InnovationBatch)
CFGUARD_PUBSUB(ImuBatch)
CFGUARD_PUBSUB(Decks)
CFGUARD_PUBSUB(NamedValues)
CFGUARD_PUBSUB(LinkStatus)
CFGUARD_PUBSUB(Capability)
CFGUARD_PUBSUB(FaultEvent)
CFGUARD_PUBSUB(UnbalanceHealth)
CFGUARD_PUBSUB(Heartbeat)
CFGUARD_PUBSUB(OverrideCommand)
CFGUARD_PUBSUB(OverrideAck)
#undef CFGUARD_PUBSUB

/// The type a participant registers: the generated one, with its instance key computed under a
/// lock. The generated getKey() serializes the key into one buffer of the type object's own,
/// and Fast DDS 2.9 calls it outside any writer lock, so two threads writing one keyed topic
/// (the gateway's bridges on the state, link and ack topics; the arbiter's callbacks on the
/// override topic) corrupted each other's key, and a sample could land in another vehicle's
/// instance. Found by ThreadSanitizer (`deploy/test.sh --tsan`, docs/dds.md).
template <class T>
class KeyLockedType : public PubSub<T>::type {
public:
    bool getKey(void* data, fastrtps::rtps::InstanceHandle_t* handle, bool force_md5) override {
        const std::lock_guard lock(mutex_);
        return PubSub<T>::type::getKey(data, handle, force_md5);
    }

private:
    std::mutex mutex_;
};

Handle handle_of(const fdds::InstanceHandle_t& h) {
    Handle out{};
    for (std::size_t i = 0; i < out.size(); ++i) {
        out[i] = h.value[i];
    }
    return out;
}

const char* env(const char* name) {
    const char* v = std::getenv(name);
    return v != nullptr && *v != '\0' ? v : nullptr;
}

}  // namespace

std::uint64_t now_ns() {
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                          std::chrono::system_clock::now().time_since_epoch())
                                          .count());
}

std::string host_name() {
    char buf[256] = {};
    if (::gethostname(buf, sizeof buf - 1) != 0) {
        return "unknown";
    }
    return buf;
}

std::string to_string(const Handle& h) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%02x%02x%02x%02x", h[12], h[13], h[14], h[15]);
    return buf;
}

// ---- participant ----

/// Discovery as it happens: participants by GUID prefix, endpoints by GUID (both as text).
struct DiscoveryLog : fdds::DomainParticipantListener {
    mutable std::mutex mutex;
    std::string own_prefix;  // under mutex: our own endpoints are not listed
    std::map<std::string, std::string> participants;
    std::map<std::string, std::pair<std::string, DiscoveredEndpoint>> endpoints;  // → prefix

    template <class G>
    static std::string text(const G& g) {
        std::ostringstream o;
        o << g;
        return o.str();
    }

    void on_participant_discovery(fdds::DomainParticipant*,
                                  fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
        using S = fastrtps::rtps::ParticipantDiscoveryInfo;
        const std::string prefix = text(info.info.m_guid.guidPrefix);
        const std::lock_guard lock(mutex);
        if (info.status == S::DISCOVERED_PARTICIPANT || info.status == S::CHANGED_QOS_PARTICIPANT) {
            participants[prefix] = info.info.m_participantName.to_string();
            return;
        }
        participants.erase(prefix);
        std::erase_if(endpoints, [&](const auto& e) { return e.second.first == prefix; });
    }

    template <class Data>
    void endpoint(const Data& d, bool writer, bool removed) {
        const std::string prefix = text(d.guid().guidPrefix);
        const std::string guid = text(d.guid());
        const std::lock_guard lock(mutex);
        if (prefix == own_prefix) {
            return;
        }
        if (removed) {
            endpoints.erase(guid);
            return;
        }
        endpoints[guid] = {
            prefix,
            DiscoveredEndpoint{d.topicName().to_string(), d.typeName().to_string(), writer, {}}};
    }

    void on_publisher_discovery(fdds::DomainParticipant*,
                                fastrtps::rtps::WriterDiscoveryInfo&& info) override {
        endpoint(info.info, true,
                 info.status == fastrtps::rtps::WriterDiscoveryInfo::REMOVED_WRITER);
    }
    void on_subscriber_discovery(fdds::DomainParticipant*,
                                 fastrtps::rtps::ReaderDiscoveryInfo&& info) override {
        endpoint(info.info, false,
                 info.status == fastrtps::rtps::ReaderDiscoveryInfo::REMOVED_READER);
    }

    std::vector<DiscoveredParticipant> names() const {
        const std::lock_guard lock(mutex);
        std::vector<DiscoveredParticipant> out;
        for (const auto& [prefix, name] : participants) {
            out.push_back({prefix, name});
        }
        return out;
    }

    std::vector<DiscoveredEndpoint> list() const {
        const std::lock_guard lock(mutex);
        std::vector<DiscoveredEndpoint> out;
        for (const auto& [guid, e] : endpoints) {
            DiscoveredEndpoint d = e.second;
            const auto name = participants.find(e.first);
            d.participant =
                name != participants.end() && !name->second.empty() ? name->second : e.first;
            out.push_back(std::move(d));
        }
        return out;
    }
};

/// A UDPv4 transport of the profile that counts the datagrams it hands to Fast DDS
/// (ParticipantOptions::count_udp_datagrams); everything else is the wrapped transport's.
class CountingUdpTransport final : public eprosima::fastdds::rtps::ChainingTransport {
public:
    CountingUdpTransport(const eprosima::fastdds::rtps::ChainingTransportDescriptor& d,
                         std::atomic<std::uint64_t>& received)
        : ChainingTransport(d), received_(received) {}

    eprosima::fastdds::rtps::TransportDescriptorInterface* get_configuration() override {
        return low_level_transport_->get_configuration();
    }
    bool send(fastrtps::rtps::SenderResource* low, const fastrtps::rtps::octet* buffer,
              std::uint32_t size, fastrtps::rtps::LocatorsIterator* begin,
              fastrtps::rtps::LocatorsIterator* end,
              const std::chrono::steady_clock::time_point& timeout) override {
        return low->send(buffer, size, begin, end, timeout);
    }
    void receive(eprosima::fastdds::rtps::TransportReceiverInterface* next,
                 const fastrtps::rtps::octet* buffer, std::uint32_t size,
                 const fastrtps::rtps::Locator_t& local,
                 const fastrtps::rtps::Locator_t& remote) override {
        received_.fetch_add(1, std::memory_order_relaxed);
        next->OnDataReceived(buffer, size, local, remote);
    }

private:
    std::atomic<std::uint64_t>& received_;
};

struct CountingUdpDescriptor final : public eprosima::fastdds::rtps::ChainingTransportDescriptor {
    CountingUdpDescriptor(
        std::shared_ptr<eprosima::fastdds::rtps::TransportDescriptorInterface> udp,
        std::atomic<std::uint64_t>& received)
        : ChainingTransportDescriptor(std::move(udp)), received_(&received) {}
    [[nodiscard]] eprosima::fastdds::rtps::TransportInterface* create_transport() const override {
        return new CountingUdpTransport(*this, *received_);
    }

private:
    std::atomic<std::uint64_t>* received_;
};

struct Participant::Impl {
    std::unique_ptr<DiscoveryLog> discovery;  // before the participant: it outlives it
    fdds::DomainParticipant* participant = nullptr;
    fdds::Publisher* publisher = nullptr;
    fdds::Subscriber* subscriber = nullptr;
    std::map<std::string, fdds::Topic*> topics;
    std::set<std::string> types;
    std::string name;
    std::string qos_file;
    int domain = 0;
    Counters counters;
    bool counts_udp = false;  // a UDPv4 transport of the profile is counted
    std::mutex mutex;

    /// The topic (created once) of a type (registered once).
    template <class T>
    std::variant<fdds::Topic*, std::string> topic_for(const std::string& topic) {
        std::lock_guard lock(mutex);
        fdds::TypeSupport type(new KeyLockedType<T>());
        const std::string type_name = type.get_type_name();
        if (types.insert(type_name).second &&
            type.register_type(participant) != ReturnCode_t::RETCODE_OK) {
            types.erase(type_name);
            return "cannot register type " + type_name;
        }
        if (const auto found = topics.find(topic); found != topics.end()) {
            return found->second;
        }
        fdds::Topic* t = participant->create_topic(topic, type_name, fdds::TOPIC_QOS_DEFAULT);
        if (t == nullptr) {
            return "cannot create topic " + topic;
        }
        topics[topic] = t;
        return t;
    }
};

Participant::Participant(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Participant::~Participant() {
    if (impl_ && impl_->participant != nullptr) {
        impl_->participant->delete_contained_entities();
        fdds::DomainParticipantFactory::get_instance()->delete_participant(impl_->participant);
    }
}

const std::string& Participant::name() const { return impl_->name; }
int Participant::domain() const { return impl_->domain; }
Counters& Participant::counters() { return impl_->counters; }

bool Participant::counts_udp() const { return impl_->counts_udp; }
const std::string& Participant::qos_file() const { return impl_->qos_file; }
std::vector<DiscoveredEndpoint> Participant::discovered() const {
    return impl_->discovery ? impl_->discovery->list() : std::vector<DiscoveredEndpoint>{};
}

std::vector<DiscoveredParticipant> Participant::participants() const {
    return impl_->discovery ? impl_->discovery->names() : std::vector<DiscoveredParticipant>{};
}

namespace {
/// Whether every server of a parsed list is reached over UDPv4: the profiles' only transport
/// between hosts (an IPv6 address would parse, and never be reached).
bool all_udpv4(const eprosima::fastdds::rtps::RemoteServerList_t& list) {
    return std::all_of(list.begin(), list.end(), [](const auto& s) {
        return !s.metatrafficUnicastLocatorList.empty() &&
               std::all_of(s.metatrafficUnicastLocatorList.begin(),
                           s.metatrafficUnicastLocatorList.end(),
                           [](const auto& l) { return l.kind == LOCATOR_KIND_UDPv4; });
    });
}

/// Discovery through servers (a client) or as one: set on the profile's QoS. The address
/// syntax is the ROS_DISCOVERY_SERVER one, parsed by Fast DDS itself.
std::optional<std::string> set_discovery(const ParticipantOptions& o, std::string& described,
                                         fdds::DomainParticipantQos& pq) {
    namespace rtps = eprosima::fastdds::rtps;
    auto& d = pq.wire_protocol().builtin.discovery_config;
    if (o.serve_discovery) {
        const auto& s = *o.serve_discovery;
        if (s.id < 0 || s.id > 255) {
            return "discovery server id " + std::to_string(s.id) + " is outside 0..255";
        }
        // The server's own locator, parsed as a one-server list at its id's position.
        rtps::RemoteServerList_t self;
        const std::string at = std::string(static_cast<std::size_t>(s.id), ';') + s.listen;
        if (s.listen.empty() || !rtps::load_environment_server_info(at, self) || self.empty() ||
            !all_udpv4(self)) {
            return "cannot listen for discovery on '" + s.listen + "': expected IPv4ADDR:PORT";
        }
        d.discoveryProtocol = fastrtps::rtps::DiscoveryProtocol_t::SERVER;
        pq.wire_protocol().prefix = self.back().guidPrefix;
        pq.wire_protocol().builtin.metatrafficUnicastLocatorList =
            self.back().metatrafficUnicastLocatorList;
        described = "discovery server " + std::to_string(s.id) + " on " + s.listen;
        return std::nullopt;
    }
    std::string servers = o.discovery_servers;
    if (servers.empty()) {
        if (const char* e = env("CFGUARD_DISCOVERY_SERVER")) {
            servers = e;
        }
    }
    if (servers.empty()) {
        return std::nullopt;
    }
    rtps::RemoteServerList_t list;
    if (!rtps::load_environment_server_info(servers, list) || list.empty() || !all_udpv4(list)) {
        return "cannot use the discovery servers '" + servers +
               "': expected IPv4ADDR:PORT (or a host name), several separated by ';'";
    }
    d.discoveryProtocol = fastrtps::rtps::DiscoveryProtocol_t::CLIENT;
    d.m_DiscoveryServers = list;
    described = "discovery through " + servers;
    return std::nullopt;
}
}  // namespace

std::variant<std::unique_ptr<Participant>, std::string> Participant::create(
    const ParticipantOptions& o) {
    auto impl = std::make_unique<Impl>();
    impl->name = o.service + "@" + host_name();
    if (o.domain) {
        impl->domain = *o.domain;
    } else if (const char* d = env("CFGUARD_DOMAIN")) {
        char* end = nullptr;
        const long v = std::strtol(d, &end, 10);
        if (end == d || *end != '\0' || v < 0 || v > 232) {
            return std::string("CFGUARD_DOMAIN must be a domain id 0..232, not '") + d + "'";
        }
        impl->domain = static_cast<int>(v);
    }
    if (impl->domain < 0 || impl->domain > 232) {
        return "domain id " + std::to_string(impl->domain) + " is outside 0..232";
    }
    if (o.qos_file) {
        impl->qos_file = *o.qos_file;
    } else if (const char* f = env("FASTRTPS_DEFAULT_PROFILES_FILE")) {
        impl->qos_file = f;
    } else {
        impl->qos_file = CFGUARD_QOS_FILE;
    }
    if (o.batch_scheduling) {
        sched_param param{};
        param.sched_priority = 0;
        if (::sched_setscheduler(0, SCHED_BATCH, &param) != 0) {
            spdlog::warn("{}: SCHED_BATCH refused ({}); running with the normal policy", impl->name,
                         std::strerror(errno));
        }
    }
    auto* factory = fdds::DomainParticipantFactory::get_instance();
    // Loaded explicitly before any QoS is copied: the lazily loaded default would otherwise give
    // the built-in profile, which multicasts on every interface.
    if (factory->load_XML_profiles_file(impl->qos_file) != ReturnCode_t::RETCODE_OK) {
        return "cannot load the QoS profiles in " + impl->qos_file;
    }
    std::string profile = o.participant_profile;
    if (profile.empty()) {
        const char* p = env("CFGUARD_PARTICIPANT_PROFILE");
        profile = p != nullptr ? p : "cfguard_participant";
    }
    fdds::DomainParticipantQos pq;
    if (factory->get_participant_qos_from_profile(profile, pq) != ReturnCode_t::RETCODE_OK) {
        return "no participant profile '" + profile + "' in " + impl->qos_file;
    }
    pq.name(impl->name);
    if (o.count_udp_datagrams) {
        for (auto& t : pq.transport().user_transports) {
            if (dynamic_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor*>(t.get()) !=
                nullptr) {
                t = std::make_shared<CountingUdpDescriptor>(t,
                                                            impl->counters.udp_datagrams_received);
                impl->counts_udp = true;
            }
        }
    }
    std::string discovery = "simple discovery";
    if (auto e = set_discovery(o, discovery, pq)) {
        return *e;
    }
    if (o.track_discovery) {
        impl->discovery = std::make_unique<DiscoveryLog>();
        impl->participant = factory->create_participant(impl->domain, pq, impl->discovery.get(),
                                                        fdds::StatusMask::none());
        if (impl->participant != nullptr) {
            // Set before any endpoint of ours exists; what came before is remote anyway.
            const std::lock_guard lock(impl->discovery->mutex);
            impl->discovery->own_prefix = DiscoveryLog::text(impl->participant->guid().guidPrefix);
        }
    } else {
        impl->participant = factory->create_participant(impl->domain, pq);
    }
    if (impl->participant == nullptr) {
        return "cannot create a DDS participant on domain " + std::to_string(impl->domain);
    }
    fdds::PublisherQos pub = impl->participant->get_default_publisher_qos();
    fdds::SubscriberQos sub = impl->participant->get_default_subscriber_qos();
    for (const auto& p : o.partitions) {
        pub.partition().push_back(p.c_str());
        sub.partition().push_back(p.c_str());
    }
    impl->publisher = impl->participant->create_publisher(pub);
    impl->subscriber = impl->participant->create_subscriber(sub);
    if (impl->publisher == nullptr || impl->subscriber == nullptr) {
        factory->delete_participant(impl->participant);
        return std::string("cannot create the publisher and subscriber");
    }
    spdlog::info("{}: DDS domain {}, profile {} from {}, {}{}", impl->name, impl->domain, profile,
                 impl->qos_file, discovery, o.partitions.empty() ? "" : ", partitions set");
    return std::unique_ptr<Participant>(new Participant(std::move(impl)));
}

// ---- writer ----

template <class T>
struct Writer<T>::Impl : fdds::DataWriterListener {
    fdds::Publisher* publisher = nullptr;
    fdds::DataWriter* writer = nullptr;
    Counters* counters = nullptr;
    std::string topic;
    std::string service;

    void on_offered_incompatible_qos(fdds::DataWriter*,
                                     const fdds::OfferedIncompatibleQosStatus& s) override {
        ++counters->incompatible_qos;
        spdlog::error(
            "{}: a reader of {} wants QoS this writer does not offer (policy id {}): "
            "it gets nothing",
            service, topic, s.last_policy_id);
    }
    void on_liveliness_lost(fdds::DataWriter*, const fdds::LivelinessLostStatus&) override {
        ++counters->liveliness_lost;
        spdlog::warn("{}: liveliness lease of {} missed", service, topic);
    }
    void on_offered_deadline_missed(fdds::DataWriter*,
                                    const fdds::OfferedDeadlineMissedStatus&) override {
        ++counters->deadline_missed;
    }
};

template <class T>
Writer<T>::Writer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

template <class T>
Writer<T>::~Writer() {
    if (impl_ && impl_->writer != nullptr) {
        impl_->writer->set_listener(nullptr);
        impl_->publisher->delete_datawriter(impl_->writer);
    }
}

template <class T>
bool Writer<T>::write(const T& sample) {
    if (!impl_->writer->write(const_cast<T*>(&sample))) {
        ++impl_->counters->write_failures;
        return false;
    }
    return true;
}

template <class T>
bool Writer<T>::assert_liveliness() {
    return impl_->writer->assert_liveliness() == ReturnCode_t::RETCODE_OK;
}

template <class T>
int Writer<T>::matched() const {
    fdds::PublicationMatchedStatus s;
    impl_->writer->get_publication_matched_status(s);
    return s.current_count;
}

template <class T>
std::variant<std::unique_ptr<Writer<T>>, std::string> Participant::writer(
    const std::string& topic, const std::string& profile) {
    auto t = impl_->topic_for<T>(topic);
    if (auto* e = std::get_if<std::string>(&t)) {
        return *e;
    }
    auto w = std::make_unique<typename Writer<T>::Impl>();
    w->publisher = impl_->publisher;
    w->counters = &impl_->counters;
    w->topic = topic;
    w->service = impl_->name;
    fdds::DataWriterQos q;
    if (impl_->publisher->get_datawriter_qos_from_profile(profile, q) != ReturnCode_t::RETCODE_OK) {
        return "no data-writer profile '" + profile + "' in " + impl_->qos_file;
    }
    w->writer = impl_->publisher->create_datawriter(std::get<fdds::Topic*>(t), q, w.get(),
                                                    fdds::StatusMask::all());
    if (w->writer == nullptr) {
        return "cannot create a writer on " + topic + " with profile " + profile;
    }
    return std::unique_ptr<Writer<T>>(new Writer<T>(std::move(w)));
}

// ---- reader ----

template <class T>
struct Reader<T>::Impl : fdds::DataReaderListener {
    fdds::Subscriber* subscriber = nullptr;
    fdds::DataReader* reader = nullptr;
    Counters* counters = nullptr;
    std::string topic;
    std::string service;
    Callback callback;
    LivelinessCallback on_liveliness;
    SilenceCallback on_silence;
    std::int64_t deadline_ms = 0;  // the profile's, 0 when infinite

    static constexpr bool kKeyed = requires(const T& s) { s.vehicle(); };

    // Silence on the arrival clock (freshness.hpp): samples arrive on a DDS thread, the check
    // runs on its own; Fast DDS 2.9's deadline callback is only counted (docs/dds.md).
    std::mutex freshness_mutex;
    std::optional<Freshness> freshness;
    std::condition_variable checker_cv;
    bool stopping = false;  // under freshness_mutex
    std::thread checker;

    void start_checker() {
        if constexpr (kKeyed) {
            if (deadline_ms == 0 || !on_silence) {
                return;
            }
            freshness.emplace(std::chrono::milliseconds(deadline_ms));
            // A tenth of the deadline: a silence is reported at most that late.
            const auto period =
                std::chrono::milliseconds(std::max<std::int64_t>(deadline_ms / 10, 10));
            checker = std::thread([this, period] {
                std::unique_lock lock(freshness_mutex);
                while (!checker_cv.wait_for(lock, period, [this] { return stopping; })) {
                    const auto silent = freshness->expired(std::chrono::steady_clock::now());
                    lock.unlock();
                    for (const auto& vehicle : silent) {
                        spdlog::warn("{}: {} silent on {}: nothing for {} ms", service, vehicle,
                                     topic, deadline_ms);
                        on_silence(vehicle, true);
                    }
                    lock.lock();
                }
            });
        }
    }
    void stop_checker() {
        {
            const std::lock_guard lock(freshness_mutex);
            stopping = true;
        }
        checker_cv.notify_all();
        if (checker.joinable()) {
            checker.join();
        }
    }

    struct Return {
        std::string vehicle;
        std::int64_t silent_ms;
    };
    /// Notes the sample's arrival; a vehicle back from a silence is returned, to be reported
    /// once its sample has been delivered.
    std::optional<Return> seen(const T& sample) {
        if constexpr (kKeyed) {
            const std::lock_guard lock(freshness_mutex);
            if (!freshness) {
                return std::nullopt;
            }
            std::string vehicle = sample.vehicle().c_str();
            if (auto was = freshness->seen(vehicle, std::chrono::steady_clock::now())) {
                return Return{std::move(vehicle), was->count()};
            }
            return std::nullopt;
        } else {
            return std::nullopt;
        }
    }

    void report_back(const Return& r) {
        spdlog::info("{}: {} back on {} after {} ms of silence", service, r.vehicle, topic,
                     r.silent_ms);
        if (on_silence) {
            on_silence(r.vehicle, false);
        }
    }

    void on_data_available(fdds::DataReader* r) override {
        T sample;
        fdds::SampleInfo info;
        while (r->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
            if (!info.valid_data) {
                continue;  // an instance state change: meaning travels in fields, not disposes
            }
            const auto returned = seen(sample);
            const auto ts = info.source_timestamp;
            callback(std::move(sample),
                     SampleMeta{handle_of(info.publication_handle),
                                static_cast<std::int64_t>(ts.seconds()) * 1000000000 +
                                    static_cast<std::int64_t>(ts.nanosec())});
            if (returned) {
                report_back(*returned);
            }
            sample = T{};
        }
    }
    void on_requested_incompatible_qos(fdds::DataReader*,
                                       const fdds::RequestedIncompatibleQosStatus& s) override {
        ++counters->incompatible_qos;
        spdlog::error(
            "{}: a writer of {} offers QoS this reader cannot accept (policy id {}): "
            "its samples never arrive",
            service, topic, s.last_policy_id);
    }
    void on_requested_deadline_missed(fdds::DataReader*,
                                      const fdds::RequestedDeadlineMissedStatus&) override {
        // Counted only: Fast DDS 2.9 reports its timer's owner instance, which is not always
        // the one that missed (docs/dds.md, "Silence"); Freshness decides.
        ++counters->deadline_missed;
    }
    void on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) override {
        ++counters->liveliness_changed;
        if (on_liveliness) {
            // Lost or gone: the alive count drops; back or new: it rises.
            on_liveliness({handle_of(s.last_publication_handle), s.alive_count_change > 0});
        }
    }
    void on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& s) override {
        counters->samples_lost += static_cast<std::uint64_t>(s.total_count_change);
    }
};

template <class T>
Reader<T>::Reader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

template <class T>
Reader<T>::~Reader() {
    if (impl_) {
        impl_->stop_checker();  // before the callbacks it calls go
    }
    if (impl_ && impl_->reader != nullptr) {
        impl_->reader->set_listener(nullptr);
        impl_->subscriber->delete_datareader(impl_->reader);
    }
}

template <class T>
int Reader<T>::matched() const {
    fdds::SubscriptionMatchedStatus s;
    impl_->reader->get_subscription_matched_status(s);
    return s.current_count;
}

template <class T>
std::variant<std::unique_ptr<Reader<T>>, std::string> Participant::reader(
    const std::string& topic, const std::string& profile, typename Reader<T>::Callback cb,
    typename Reader<T>::LivelinessCallback on_liveliness,
    typename Reader<T>::SilenceCallback on_silence) {
    auto t = impl_->topic_for<T>(topic);
    if (auto* e = std::get_if<std::string>(&t)) {
        return *e;
    }
    auto r = std::make_unique<typename Reader<T>::Impl>();
    r->subscriber = impl_->subscriber;
    r->counters = &impl_->counters;
    r->topic = topic;
    r->service = impl_->name;
    r->callback = std::move(cb);
    r->on_liveliness = std::move(on_liveliness);
    r->on_silence = std::move(on_silence);
    fdds::DataReaderQos q;
    if (impl_->subscriber->get_datareader_qos_from_profile(profile, q) !=
        ReturnCode_t::RETCODE_OK) {
        return "no data-reader profile '" + profile + "' in " + impl_->qos_file;
    }
    if (const auto& d = q.deadline().period; d != fastrtps::c_TimeInfinite) {
        r->deadline_ms = static_cast<std::int64_t>(d.seconds) * 1000 + d.nanosec / 1000000;
    }
    r->start_checker();
    r->reader = impl_->subscriber->create_datareader(std::get<fdds::Topic*>(t), q, r.get(),
                                                     fdds::StatusMask::all());
    if (r->reader == nullptr) {
        r->stop_checker();
        return "cannot create a reader on " + topic + " with profile " + profile;
    }
    return std::unique_ptr<Reader<T>>(new Reader<T>(std::move(r)));
}

template <class T>
std::vector<std::uint8_t> to_cdr(const T& sample) {
    // The type object's constructor works out the largest serialized size and allocates a key
    // buffer: per sample, 2 % of the recorder's time in perf went to the former alone. One per
    // thread is enough.
    thread_local typename PubSub<T>::type type;
    auto* data = const_cast<T*>(&sample);  // serialize() takes void*; it only reads
    eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(data)());
    if (!type.serialize(data, &payload)) {
        return {};
    }
    return std::vector<std::uint8_t>(payload.data, payload.data + payload.length);
}

template <class T>
bool from_cdr(const std::uint8_t* data, std::size_t size, T& sample) {
    if (data == nullptr || size < 4 || size > std::numeric_limits<std::uint32_t>::max()) {
        return false;
    }
    thread_local typename PubSub<T>::type type;
    eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(size));
    std::memcpy(payload.data, data, size);
    payload.length = static_cast<std::uint32_t>(size);
    T decoded;
    try {
        if (!type.deserialize(&payload, &decoded)) {
            return false;
        }
    } catch (...) {  // fastcdr throws on lengths beyond the bounds or the buffer
        return false;
    }
    sample = std::move(decoded);
    return true;
}

#define CFGUARD_INSTANTIATE(T)                                                                    \
    template std::vector<std::uint8_t> to_cdr<msg::T>(const msg::T&);                             \
    template bool from_cdr<msg::T>(const std::uint8_t*, std::size_t, msg::T&);                    \
    template class Writer<msg::T>;                                                                \
    template class Reader<msg::T>;                                                                \
    template std::variant<std::unique_ptr<Writer<msg::T>>, std::string>                           \
    Participant::writer<msg::T>(const std::string&, const std::string&);                          \
    template std::variant<std::unique_ptr<Reader<msg::T>>, std::string>                           \
    Participant::reader<msg::T>(const std::string&, const std::string&, Reader<msg::T>::Callback, \
                                Reader<msg::T>::LivelinessCallback,                               \
                                Reader<msg::T>::SilenceCallback);
CFGUARD_INSTANTIATE(State)
CFGUARD_INSTANTIATE(InnovationBatch)
CFGUARD_INSTANTIATE(ImuBatch)
CFGUARD_INSTANTIATE(Decks)
CFGUARD_INSTANTIATE(NamedValues)
CFGUARD_INSTANTIATE(LinkStatus)
CFGUARD_INSTANTIATE(Capability)
CFGUARD_INSTANTIATE(FaultEvent)
CFGUARD_INSTANTIATE(UnbalanceHealth)
CFGUARD_INSTANTIATE(Heartbeat)
CFGUARD_INSTANTIATE(OverrideCommand)
CFGUARD_INSTANTIATE(OverrideAck)
#undef CFGUARD_INSTANTIATE

}  // namespace cfguard::dds

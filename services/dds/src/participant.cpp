// SPDX-License-Identifier: Apache-2.0
// The participant: its creation from the options and the QoS profile, the discovery log, the
// counting UDP transport; the clock and host names every service stamps with.
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/ChainingTransport.h>
#include <fastdds/rtps/transport/ChainingTransportDescriptor.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <filesystem>
#include <sstream>

#include "dds_internal.hpp"
#include "layout.hpp"
#include "security.hpp"

namespace cfguard::dds {

namespace {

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

    /// The name of the participant with this GUID prefix, or the prefix itself when its name
    /// is not known (yet).
    std::string name_of(const fastrtps::rtps::GuidPrefix_t& prefix) const {
        const std::string id = text(prefix);
        const std::lock_guard lock(mutex);
        const auto found = participants.find(id);
        return found != participants.end() && !found->second.empty() ? found->second : id;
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
std::optional<std::chrono::milliseconds> Participant::lease() const { return impl_->lease; }
std::vector<DiscoveredEndpoint> Participant::discovered() const {
    return impl_->discovery ? impl_->discovery->list() : std::vector<DiscoveredEndpoint>{};
}

std::vector<DiscoveredParticipant> Participant::participants() const {
    return impl_->discovery ? impl_->discovery->names() : std::vector<DiscoveredParticipant>{};
}
std::string Participant::participant_of(const Handle& writer) const {
    fastrtps::rtps::GuidPrefix_t prefix;
    std::copy_n(writer.begin(), prefix.size, prefix.value);
    return impl_->discovery ? impl_->discovery->name_of(prefix) : DiscoveryLog::text(prefix);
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
// DDS-Security from the lab's directory (services/security): Fast DDS' built-in plugins, each
// file checked first, so that a missing or expired certificate is a sentence and not Fast DDS'
// "cannot create participant".
std::optional<std::string> set_security(const ParticipantOptions& o, std::string& described,
                                        fdds::DomainParticipantQos& pq) {
    std::string dir = o.security_dir;
    if (dir.empty()) {
        const char* d = env("CFGUARD_SECURITY_DIR");
        dir = d != nullptr ? d : "";
    }
    if (dir.empty()) {
        return std::nullopt;
    }
    std::string identity = o.identity;
    if (identity.empty()) {
        const char* i = env("CFGUARD_SECURITY_IDENTITY");
        identity = i != nullptr && *i != '\0' ? i : security::default_identity(o.service);
    }
    std::error_code ec;
    dir = std::filesystem::absolute(dir, ec).string();
    const auto checked = security::check_identity(dir, identity, std::time(nullptr));
    if (const auto* e = std::get_if<std::string>(&checked)) {
        return "DDS-Security (" + dir + ", identity " + identity + "): " + *e;
    }
    const auto& f = std::get<security::IdentityFiles>(checked);
    auto& props = pq.properties().properties();
    const auto uri = [](const std::string& path) { return "file://" + path; };
    props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", uri(f.ca));
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(f.certificate));
    props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", uri(f.private_key));
    props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", uri(f.ca));
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", uri(f.governance));
    props.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", uri(f.permissions));
    props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
    described = "DDS-Security on as " + identity + " (role " + f.role + ")";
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
        impl->qos_file = svc::layout::qos_file();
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
    std::string secured = "DDS-Security off";
    if (auto e = set_security(o, secured, pq)) {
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
    if (const auto& l = pq.wire_protocol().builtin.discovery_config.leaseDuration;
        l != fastrtps::c_TimeInfinite) {
        impl->lease = std::chrono::milliseconds(static_cast<std::int64_t>(l.seconds) * 1000 +
                                                l.nanosec / 1000000);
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
    spdlog::info("{}: DDS domain {}, profile {} from {}, {}{}, {}", impl->name, impl->domain,
                 profile, impl->qos_file, discovery, o.partitions.empty() ? "" : ", partitions set",
                 secured);
    return std::unique_ptr<Participant>(new Participant(std::move(impl)));
}

}  // namespace cfguard::dds

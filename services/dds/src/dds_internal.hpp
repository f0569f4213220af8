// SPDX-License-Identifier: Apache-2.0
// What the parts of cfguard::dds (participant.cpp, writer.cpp, reader.cpp, cdr.cpp) share: the
// topic types and their generated support, the participant's state, Fast DDS' names.
#pragma once

#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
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
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <variant>

#include "cfguard/dds/dds.hpp"
#include "faultPubSubTypes.h"
#include "overridePubSubTypes.h"
#include "telemetryPubSubTypes.h"

/// Every topic type, once: X(State) ... for each generated msg type the library instantiates.
#define CFGUARD_TOPIC_TYPES(X) \
    X(State)                   \
    X(InnovationBatch)         \
    X(ImuBatch)                \
    X(Decks)                   \
    X(NamedValues)             \
    X(LinkStatus)              \
    X(Capability)              \
    X(FaultEvent)              \
    X(FleetFault)              \
    X(UnbalanceHealth)         \
    X(ResidualHealth)          \
    X(Heartbeat)               \
    X(OverrideCommand)         \
    X(OverrideAck)             \
    X(OperatorRequest)

namespace cfguard::dds {

namespace fdds = eprosima::fastdds::dds;
namespace fastrtps = eprosima::fastrtps;
using eprosima::fastrtps::types::ReturnCode_t;

namespace detail {

/// The type support fastddsgen generated for a topic type.
template <class T>
struct PubSub;
#define CFGUARD_PUBSUB(T)                \
    template <>                          \
    struct PubSub<msg::T> {              \
        using type = msg::T##PubSubType; \
    };
CFGUARD_TOPIC_TYPES(CFGUARD_PUBSUB)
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

inline Handle handle_of(const fdds::InstanceHandle_t& h) {
    Handle out{};
    for (std::size_t i = 0; i < out.size(); ++i) {
        out[i] = h.value[i];
    }
    return out;
}

}  // namespace detail

struct DiscoveryLog;  // participant.cpp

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
    std::optional<std::chrono::milliseconds> lease;
    std::mutex mutex;

    /// The topic (created once) of a type (registered once).
    template <class T>
    std::variant<fdds::Topic*, std::string> topic_for(const std::string& topic) {
        std::lock_guard lock(mutex);
        fdds::TypeSupport type(new detail::KeyLockedType<T>());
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

}  // namespace cfguard::dds

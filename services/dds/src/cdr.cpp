// SPDX-License-Identifier: Apache-2.0
// A sample's CDR bytes and back, as the recorder stores them and replay reads them.
#include <cstring>
#include <limits>

#include "dds_internal.hpp"

namespace cfguard::dds {

using namespace detail;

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

#define CFGUARD_INSTANTIATE(T)                                        \
    template std::vector<std::uint8_t> to_cdr<msg::T>(const msg::T&); \
    template bool from_cdr<msg::T>(const std::uint8_t*, std::size_t, msg::T&);
CFGUARD_TOPIC_TYPES(CFGUARD_INSTANTIATE)
#undef CFGUARD_INSTANTIATE

}  // namespace cfguard::dds

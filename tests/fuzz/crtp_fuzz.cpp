// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: any bytes, as a received CRTP packet, through every decoder.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "cfguard/crtp/app.hpp"
#include "cfguard/crtp/commands.hpp"
#include "cfguard/crtp/log.hpp"
#include "cfguard/crtp/setpoint.hpp"

using namespace cfguard::gateway::crtp;

namespace {
constexpr std::array<std::uint8_t, 6> kParamTypes{0x08, 0x01, 0x06, 0x05, 0x0A, 0x07};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const auto parsed = Packet::parse(std::span<const std::uint8_t>(data, size));
    const auto* p = std::get_if<Packet>(&parsed);
    if (p == nullptr) {
        return 0;
    }
    static const std::vector<LogType> layouts[] = {
        {LogType::kFloat, LogType::kFloat, LogType::kFloat},
        {LogType::kFp16, LogType::kInt8, LogType::kUint32, LogType::kInt16},
        {}};
    static_cast<void>(p->is_null());
    static_cast<void>(decode_toc_info(*p));
    static_cast<void>(decode_toc_item(*p));
    static_cast<void>(decode_control_reply(*p));
    static_cast<void>(log_data_block(*p));
    for (const auto& l : layouts) {
        static_cast<void>(decode_log_data(*p, l));
    }
    static_cast<void>(decode_setpoint(*p));
    static_cast<void>(decode_rpyt(*p));
    if (const auto o = decode_override(*p); std::holds_alternative<Override>(o)) {
        // What decodes must encode again.
        if (!std::holds_alternative<Packet>(encode_override(std::get<Override>(o)))) {
            __builtin_trap();
        }
    }
    static_cast<void>(decode_override_ack(*p));
    static_cast<void>(decode_innovations(*p));
    for (const std::uint8_t t : kParamTypes) {
        static_cast<void>(decode_param_read(*p, ParamType{t}));
        static_cast<void>(decode_param_write_ack(*p, ParamType{t}));
        static_cast<void>(decode_param_value_updated(*p, ParamType{t}));
    }
    static_cast<void>(decode_param_toc_item(*p));
    static_cast<void>(decode_param_toc_info(*p));
    static_cast<void>(decode_param_set_by_name_reply(*p));
    static_cast<void>(decode_link_ping(*p));
    static_cast<void>(decode_link_source(*p));
    static_cast<void>(decode_protocol_version(*p));
    static_cast<void>(decode_firmware_version(*p));
    static_cast<void>(decode_device_type(*p));
    static_cast<void>(decode_hl_reply(*p));
    static_cast<void>(decode_hl_command(*p));
    static_cast<void>(decode_sup_command_reply(*p));
    static_cast<void>(decode_sup_state(*p));
    static_cast<void>(decode_mem_count(*p));
    static_cast<void>(decode_mem_info(*p));
    static_cast<void>(decode_mem_read(*p));
    static_cast<void>(decode_mem_write(*p));
    return 0;
}

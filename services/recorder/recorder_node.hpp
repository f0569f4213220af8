// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "cfguard/dds/dds.hpp"
#include "cfguard/recorder/recording.hpp"

namespace cfguard::svc {

/// The vehicle and the vehicle time a recording files a sample under (heartbeats and link
/// status have no vehicle time; heartbeats no vehicle).
struct SampleKey {
    std::string vehicle;
    std::optional<std::int64_t> t_us;
};
SampleKey key_of(const msg::State& m);
SampleKey key_of(const msg::InnovationBatch& m);
SampleKey key_of(const msg::ImuBatch& m);
SampleKey key_of(const msg::Decks& m);
SampleKey key_of(const msg::NamedValues& m);
SampleKey key_of(const msg::LinkStatus& m);
SampleKey key_of(const msg::Capability& m);
SampleKey key_of(const msg::FaultEvent& m);
SampleKey key_of(const msg::UnbalanceHealth& m);
SampleKey key_of(const msg::Heartbeat& m);
SampleKey key_of(const msg::OverrideCommand& m);
SampleKey key_of(const msg::OverrideAck& m);
SampleKey key_of(const msg::OperatorRequest& m);
SampleKey key_of(const msg::FleetFault& m);
SampleKey key_of(const msg::ResidualHealth& m);

/// `cfguard-recorder`: every cfguard topic (of the selected vehicles) into one recording.
int run_recorder_node(int argc, char** argv);

}  // namespace cfguard::svc

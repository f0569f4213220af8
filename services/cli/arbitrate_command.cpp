// SPDX-License-Identifier: Apache-2.0
#include "arbitrate_command.hpp"

#include <vector>

#include "event_output.hpp"

namespace cfguard::svc {

void arbitrate_stream(core::ArbiterBank& bank, std::istream& in, std::ostream& out,
                      std::ostream& err, RunSummary& summary,
                      const std::function<void(std::uint64_t)>& on_progress) {
    std::vector<core::ArbiterBank::Output> decisions;
    for_each_record(
        in, err, "arbitrate", summary,
        [&](const InputRecord& r) {
            decisions.clear();
            if (r.type == InputRecord::Type::kFault) {
                bank.process_fault(r.t_us, r.vehicle, r.name, r.active, decisions);
            } else if (r.type == InputRecord::Type::kState) {
                bank.process_state(
                    r.t_us, r.vehicle,
                    {r.vel, r.pos, r.flying, r.tumbled, r.thrust, {r.rpy[0], r.rpy[1]}}, decisions);
            } else {
                ++summary.ignored;
                return;
            }
            for (const auto& d : decisions) {
                out << decision_to_json(d.t_us, d.vehicle, d.decision) << '\n';
                ++summary.written;
            }
        },
        on_progress);
}

int run_arbitrate(const CommandOptions& options, std::ostream& err) {
    return run_command("arbitrate", options, err, "decisions",
                       [&](core::Config& config, CommandIo& io, RunSummary& summary,
                           const std::function<void(std::uint64_t)>& progress) {
                           core::ArbiterBank bank(std::move(config.arbiter));
                           arbitrate_stream(bank, io.in(), io.out(), err, summary, progress);
                           return CoreCounts::of(bank);
                       });
}

}  // namespace cfguard::svc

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
                bank.process_state(r.t_us, r.vehicle, {r.vel, r.pos, r.flying, r.tumbled},
                                   decisions);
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
    auto loaded = load_config(options.config_path);
    if (const auto* msg = std::get_if<std::string>(&loaded)) {
        err << "cfguard arbitrate: " << *msg << '\n';
        return 2;
    }
    CommandIo io;
    if (!io.open("arbitrate", options, err)) {
        return 1;
    }
    core::ArbiterBank bank(std::move(std::get<core::Config>(loaded).arbiter));
    RunSummary summary;
    const auto progress = io.progress("arbitrate", options.progress, err);
    arbitrate_stream(bank, io.in(), io.out(), err, summary, progress);
    if (progress) {
        err << '\n';
    }
    if (!io.finish("arbitrate", options, err)) {
        return 1;
    }
    err << format_summary("arbitrate", summary, CoreCounts::of(bank), "decisions") << '\n';
    return 0;
}

}  // namespace cfguard::svc

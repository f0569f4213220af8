// SPDX-License-Identifier: Apache-2.0
#include "unbalance_command.hpp"

#include <vector>

#include "event_output.hpp"

namespace cfguard::svc {

void unbalance_stream(core::UnbalanceBank& bank, std::istream& in, std::ostream& out,
                      std::ostream& err, RunSummary& summary,
                      const std::function<void(std::uint64_t)>& on_progress) {
    std::vector<core::UnbalanceBank::Report> reports;
    for_each_record(
        in, err, "unbalance", summary,
        [&](const InputRecord& r) {
            if (r.type != InputRecord::Type::kImu) {
                ++summary.ignored;
                return;
            }
            reports.clear();
            bank.process(r.t_us, r.vehicle, r.acc, r.pwm, reports);
            for (const auto& rep : reports) {
                out << estimate_to_json(rep.t_us, rep.vehicle, rep.estimate) << '\n';
                ++summary.written;
            }
        },
        on_progress);
    for (const auto& rep : bank.final_estimates()) {
        out << estimate_to_json(rep.t_us, rep.vehicle, rep.estimate) << '\n';
        ++summary.written;
    }
}

int run_unbalance(const UnbalanceOptions& options, std::ostream& err) {
    return run_command("unbalance", options, err, "estimates",
                       [&](core::Config& config, CommandIo& io, RunSummary& summary,
                           const std::function<void(std::uint64_t)>& progress) {
                           core::UnbalanceBank bank(config.unbalance, options.every_ms * 1000);
                           unbalance_stream(bank, io.in(), io.out(), err, summary, progress);
                           return CoreCounts::of(bank);
                       });
}

}  // namespace cfguard::svc

// SPDX-License-Identifier: Apache-2.0
#include "tune_command.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <ostream>
#include <sstream>

#include "cfguard/evaluate/tune.hpp"
#include "command_io.hpp"
#ifdef CFGUARD_HAVE_DDS
#include "recording_input.hpp"
#endif

namespace cfguard::svc {
namespace {

/// Nominal streams, one per vehicle, from decoded input lines (state, update, fault).
class NominalCollector {
public:
    explicit NominalCollector(std::string source) : source_(std::move(source)) {}

    void add(const InputRecord& r) {
        using Type = InputRecord::Type;
        auto& s = streams_[r.vehicle];
        s.source = source_ + " " + r.vehicle;
        if (r.type == Type::kFault) {
            faults_ += r.active ? 1 : 0;
        } else if (r.type == Type::kState) {
            const bool flying = r.flying.value_or(false);
            s.samples.emplace_back(evaluate::NominalStream::State{r.t_us, r.vel, r.pos, flying});
            // Time flown: gaps between flying states, each at most 0.1 s (link losses are not
            // flight time the detectors saw).
            auto it = last_flying_us_.find(r.vehicle);
            if (flying && it != last_flying_us_.end()) {
                s.duration_s +=
                    static_cast<double>(std::min<std::int64_t>(r.t_us - it->second, 100000)) / 1e6;
            }
            if (flying) {
                last_flying_us_[r.vehicle] = r.t_us;
            } else {
                last_flying_us_.erase(r.vehicle);
            }
        } else if (r.type == Type::kUpdate) {
            s.samples.emplace_back(
                evaluate::NominalStream::Update{r.t_us, r.name, r.innovation, r.variance, r.nis});
        }
    }
    /// Moves the streams out; warns when the input held live fault starts.
    void finish(std::vector<evaluate::NominalStream>& out, std::ostream& err) {
        if (faults_ > 0) {
            err << "cfguard tune: warning: " << source_ << " holds " << faults_
                << " fault starts decided live: is it a nominal flight?\n";
        }
        for (auto& [vehicle, s] : streams_) {
            out.push_back(std::move(s));
        }
        streams_.clear();
    }

private:
    std::string source_;
    std::map<std::string, evaluate::NominalStream> streams_;
    std::map<std::string, std::int64_t> last_flying_us_;
    std::uint64_t faults_ = 0;
};

/// One nominal stream per vehicle of a JSON-lines file (cfguard estimate's output, an export);
/// false (and why) when it cannot be read.
bool nominal_from_jsonl(const std::string& path, std::vector<evaluate::NominalStream>& out,
                        std::ostream& err) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        err << "cfguard tune: cannot read " << path << "\n";
        return false;
    }
    NominalCollector collect(path);
    RunSummary summary;
    for_each_record(in, err, "tune", summary, [&](const InputRecord& r) { collect.add(r); });
    collect.finish(out, err);
    return true;
}

#ifdef CFGUARD_HAVE_DDS
/// One nominal stream per vehicle of a recording; false (and why) when it cannot be read.
bool nominal_from_recording(const std::string& path, std::vector<evaluate::NominalStream>& out,
                            std::ostream& err) {
    auto opened = recorder::RecordingReader::open(path);
    if (auto* e = std::get_if<std::string>(&opened)) {
        err << "cfguard tune: " << *e << "\n";
        return false;
    }
    const auto& reader = *std::get<std::unique_ptr<recorder::RecordingReader>>(opened);
    NominalCollector collect(path);
    RecordingInputStats stats;
    using Type = InputRecord::Type;
    const auto error = for_each_input(
        reader, "", {Type::kState, Type::kUpdate, Type::kFault},
        [&](const InputRecord& r) { collect.add(r); }, stats);
    if (error) {
        err << "cfguard tune: " << path << ": " << *error << "\n";
        return false;
    }
    collect.finish(out, err);
    return true;
}
#endif

}  // namespace

int run_tune(const TuneCommandOptions& o, std::ostream& out, std::ostream& err) {
    auto loaded = load_config(o.config_path);
    if (const auto* e = std::get_if<std::string>(&loaded)) {
        err << "cfguard tune: " << *e << "\n";
        return 2;
    }
    const core::Config& base = std::get<core::Config>(loaded);
    std::vector<gateway::sim::Scenario> scenarios;
    for (const auto& path : o.scenarios) {
        std::ifstream in(path, std::ios::binary);
        std::stringstream text;
        text << in.rdbuf();
        if (!in) {
            err << "cfguard tune: cannot read " << path << "\n";
            return 2;
        }
        auto parsed = gateway::sim::parse_scenario(text.str());
        if (!parsed.scenario) {
            err << "cfguard tune: " << path << ": " << parsed.error.pointer
                << (parsed.error.pointer.empty() ? "" : ": ") << parsed.error.reason << "\n";
            return 2;
        }
        if (!parsed.scenario->faults.empty()) {
            err << "cfguard tune: " << path << " injects faults; tuning needs nominal flights\n";
            return 2;
        }
        scenarios.push_back(std::move(*parsed.scenario));
    }
    if (scenarios.empty() && o.flights > 0) {
        err << "cfguard tune: no nominal scenario given\n";
        return 2;
    }
    const bool tty = o.progress && isatty(STDERR_FILENO) != 0;
    std::vector<evaluate::NominalStream> nominal;
    for (const auto& path : o.recordings) {
#ifdef CFGUARD_HAVE_DDS
        if (!nominal_from_recording(path, nominal, err)) {
            return 1;
        }
#else
        err << "cfguard tune: reading recordings needs the DDS build (" << path << ")\n";
        return 2;
#endif
    }
    for (const auto& path : o.inputs) {
        if (!nominal_from_jsonl(path, nominal, err)) {
            return 1;
        }
    }
    if (o.flights == 0 && nominal.empty()) {
        err << "cfguard tune: nothing to tune on: no recording or input and --flights 0\n";
        return 2;
    }
    for (int i = 0; i < o.flights; ++i) {
        const auto& s = scenarios[static_cast<std::size_t>(i) % scenarios.size()];
        nominal.push_back(evaluate::simulate_nominal(s, o.seed + static_cast<std::uint64_t>(i)));
        if (tty) {
            err << "\rcfguard tune: nominal flight " << (i + 1) << "/" << o.flights << std::flush;
        }
    }
    if (tty) {
        err << "\n";
    }
    evaluate::TuneOptions to;
    to.seed = o.seed;
    to.delay_runs = o.delay_runs;
    to.target_arl0_s = o.target_arl0_s;
    if (tty) {
        to.progress = [&](int done, int total) {
            err << "\rcfguard tune: candidate " << done << "/" << total
                << (done == total ? "\n" : "") << std::flush;
        };
    }
    const evaluate::TuneResult r = evaluate::tune(base, nominal, to);

    for (const auto& c : r.channels) {
        char line[200];
        std::snprintf(line, sizeof line,
                      "%-8s %8zu updates  NIS mean %.2f  97/98/98.5/99th %.2f / %.2f / %.2f / "
                      "%.2f  %.2f %% above 6.63\n",
                      c.channel.c_str(), c.samples, c.mean, c.percentiles[0], c.percentiles[1],
                      c.percentiles[2], c.percentiles[3], 100.0 * c.above_chi2_99);
        out << line;
    }
    for (std::size_t i = 0; i < r.candidates.size(); ++i) {
        const auto& c = r.candidates[i];
        char line[220];
        const auto d = [](const std::optional<double>& v) {
            char b[32];
            std::snprintf(b, sizeof b, "%.3f", v.value_or(0.0));
            return v ? std::string(b) : std::string("-");
        };
        std::snprintf(line, sizeof line,
                      "drift %4.1f intercept %5.1f: %3d false alarms in %.0f s; delay 4/6/8 "
                      "sigma_R %s / %s / %s s (%d/%d/%d detected)%s\n",
                      c.drift, c.intercept, c.false_alarms, c.nominal_s, d(c.delay_s[0]).c_str(),
                      d(c.delay_s[1]).c_str(), d(c.delay_s[2]).c_str(), c.detected[0],
                      c.detected[1], c.detected[2],
                      r.chosen && *r.chosen == i ? "  <- chosen" : "");
        out << line;
    }
    if (!r.target_shown) {
        out << "note: " << r.nominal_s << " s of nominal flight cannot show an ARL0 of "
            << o.target_arl0_s << " s; ";
        if (o.flights > 0) {
            out << "fly --flights "
                << static_cast<int>(
                       std::ceil(o.target_arl0_s / std::max(r.nominal_s / o.flights, 1.0)))
                << " or more\n";
        } else {
            out << "give more nominal flights\n";
        }
    }
    bool ok = true;
    if (!o.fragment_path.empty()) {
        ok = write_text_file("tune", o.fragment_path, evaluate::fragment_json(base, r), err) && ok;
    }
    if (!o.report_path.empty()) {
        std::vector<std::pair<std::string, std::string>> plots;
        ok = write_text_file(
                 "tune", o.report_path,
                 evaluate::tune_markdown(r, o.command_line, plot_prefix(o.report_path), plots),
                 err) &&
             ok;
        for (const auto& [path, svg] : plots) {
            ok = write_text_file("tune", path, svg, err) && ok;
        }
    }
    return ok ? 0 : 1;
}

}  // namespace cfguard::svc

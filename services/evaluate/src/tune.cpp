// SPDX-License-Identifier: Apache-2.0
#include "cfguard/evaluate/tune.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <numeric>

#include "cfguard/core/detector_engine.hpp"
#include "cfguard/core/statistics.hpp"
#include "cfguard/evaluate/closed_loop.hpp"
#include "cfguard/evaluate/plot.hpp"
#include "cfguard/sim/simulator.hpp"

namespace cfguard::evaluate {
namespace {

using gateway::sim::FaultInjection;
using gateway::sim::UpdateRecord;

constexpr double kChi2Of99 = 6.635;  // chi-square(1) 99th percentile
constexpr int kCurvePoints = 200;
constexpr std::size_t kKdeSamples = 20000;

double nis_of(const NominalStream::Update& u) {
    return u.nis ? *u.nis : (u.variance > 0.0 ? u.innovation * u.innovation / u.variance : 0.0);
}

using core::nearest_rank;

ChannelNis channel_stats(const std::string& name, std::vector<double> v) {
    ChannelNis c;
    c.channel = name;
    c.samples = v.size();
    if (v.empty()) {
        return c;
    }
    std::sort(v.begin(), v.end());
    c.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
    for (std::size_t i = 0; i < kPercentiles.size(); ++i) {
        c.percentiles[i] = nearest_rank(v, kPercentiles[i]);
    }
    const auto above = std::upper_bound(v.begin(), v.end(), kChi2Of99);
    c.above_chi2_99 = static_cast<double>(v.end() - above) / static_cast<double>(v.size());
    for (int q = 1; q <= kCurvePoints; ++q) {
        const double share = static_cast<double>(q) / kCurvePoints;
        c.ecdf.emplace_back(nearest_rank(v, share * 100.0), share);
    }
    // Gaussian kernel density of log10 NIS with Silverman's bandwidth, on an even subsample
    // of the sorted values (the shape, not the tails, is what the plot is for).
    std::vector<double> logs;
    const std::size_t step = std::max<std::size_t>(1, v.size() / kKdeSamples);
    for (std::size_t i = 0; i < v.size(); i += step) {
        if (v[i] > 0.0) {
            logs.push_back(std::log10(v[i]));
        }
    }
    if (logs.size() < 2) {
        return c;
    }
    const double m =
        std::accumulate(logs.begin(), logs.end(), 0.0) / static_cast<double>(logs.size());
    double var = 0.0;
    for (const double x : logs) {
        var += (x - m) * (x - m);
    }
    const double sd = std::sqrt(var / static_cast<double>(logs.size() - 1));
    const double h = 1.06 * sd * std::pow(static_cast<double>(logs.size()), -0.2);
    if (!(h > 0.0)) {
        return c;
    }
    const double lo = logs.front() - 3.0 * h;
    const double hi = logs.back() + 3.0 * h;
    const double norm =
        1.0 / (static_cast<double>(logs.size()) * h * std::sqrt(2.0 * std::numbers::pi));
    for (int i = 0; i < kCurvePoints; ++i) {
        const double x = lo + (hi - lo) * i / (kCurvePoints - 1);
        double d = 0.0;
        for (const double s : logs) {
            const double z = (x - s) / h;
            d += std::exp(-0.5 * z * z);
        }
        c.kde.emplace_back(x, d * norm);
    }
    return c;
}

core::ResidualChannelConfig* sweep_channel(core::Config& c) {
    for (auto& ch : c.detect.residual.channels) {
        if (ch.name == "sweep") {
            return &ch;
        }
    }
    return nullptr;
}

int false_alarms(const core::DetectorConfig& config, const std::vector<NominalStream>& nominal) {
    int alarms = 0;
    std::vector<core::DetectionEvent> events;
    for (const NominalStream& s : nominal) {
        core::DetectorEngine engine(config);
        for (const auto& sample : s.samples) {
            events.clear();
            if (const auto* st = std::get_if<NominalStream::State>(&sample)) {
                engine.process(core::StateSample{st->t_us, "v", st->vel, st->pos, st->flying},
                               events);
            } else {
                const auto& u = std::get<NominalStream::Update>(sample);
                engine.process(
                    core::UpdateSample{u.t_us, "v", u.channel, u.innovation, u.variance, u.nis},
                    events);
            }
            for (const auto& e : events) {
                alarms += e.type == core::EventType::kFault && e.active &&
                                  e.kind == core::FaultKind::kRunTest && e.channel == "sweep"
                              ? 1
                              : 0;
            }
        }
    }
    return alarms;
}

gateway::sim::Scenario noisy_hover(double k) {
    gateway::sim::Scenario s;
    s.vehicle = "tune";
    s.duration_s = 14.0;
    s.strategy.base_thrust = 44600.0;
    FaultInjection f;
    f.type = FaultInjection::Type::kSweepNoise;
    f.at_s = 8.0;
    f.sigma_multiple = k;
    s.faults.push_back(f);
    return s;
}

std::string fixed(double v, int digits) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

std::string fixed(const std::optional<double>& v, int digits) {
    return v ? fixed(*v, digits) : std::string("–");
}

std::string arl_text(const Candidate& c) {
    return c.arl0_s ? fixed(*c.arl0_s, 0) + " s" : "> " + fixed(c.nominal_s, 0) + " s";
}

}  // namespace

NominalStream simulate_nominal(const gateway::sim::Scenario& scenario, std::uint64_t seed) {
    gateway::sim::Simulator sim(scenario, seed);
    NominalStream s;
    s.source = scenario.vehicle + " seed " + std::to_string(seed);
    const auto end = static_cast<std::int64_t>(std::llround(scenario.duration_s * 1e6));
    std::uint64_t tick = 0;
    while (sim.t_us() < end) {
        sim.step(nullptr, nullptr);
        ++tick;
        const std::int64_t t = sim.t_us();
        for (const UpdateRecord& u : sim.updates()) {
            s.samples.emplace_back(NominalStream::Update{
                t, u.channel == UpdateRecord::Channel::kSweep ? "sweep" : "heading", u.innovation,
                u.variance, std::nullopt});
        }
        if (tick % 10 == 0) {
            const Eigen::Vector3d v = sim.ekf().velocity_world();
            const Eigen::Vector3d p = sim.ekf().position();
            s.samples.emplace_back(NominalStream::State{
                t, {v.x(), v.y(), v.z()}, {p.x(), p.y(), p.z()}, sim.flying()});
            s.duration_s += sim.flying() ? 0.01 : 0.0;
        }
    }
    return s;
}

TuneResult tune(const core::Config& base, const std::vector<NominalStream>& nominal,
                const TuneOptions& options) {
    TuneResult r;
    std::map<std::string, std::vector<double>> nis;
    for (const NominalStream& s : nominal) {
        r.nominal_s += s.duration_s;
        for (const auto& sample : s.samples) {
            if (const auto* u = std::get_if<NominalStream::Update>(&sample)) {
                nis[u->channel].push_back(nis_of(*u));
            }
        }
    }
    for (auto& [name, values] : nis) {
        r.channels.push_back(channel_stats(name, std::move(values)));
    }
    r.target_shown = r.nominal_s >= options.target_arl0_s;

    const int total = static_cast<int>(options.drifts.size() * options.intercepts.size());
    int done = 0;
    for (const double drift : options.drifts) {
        for (const double intercept : options.intercepts) {
            Candidate c;
            c.drift = drift;
            c.intercept = intercept;
            core::Config config = base;
            if (auto* sweep = sweep_channel(config)) {
                sweep->cusum.drift = drift;
                sweep->threshold.intercept = intercept;
            }
            // The residual detector alone decides false alarms on the nominal flights.
            core::DetectorConfig residual_only = config.detect;
            residual_only.outage.enabled = false;
            residual_only.deck.enabled = false;
            residual_only.user_rules.clear();
            c.false_alarms = false_alarms(residual_only, nominal);
            c.nominal_s = r.nominal_s;
            if (c.false_alarms > 0) {
                c.arl0_s = r.nominal_s / c.false_alarms;
            }
            for (std::size_t level = 0; level < kNoiseLevels.size(); ++level) {
                double sum = 0.0;
                for (int run = 0; run < options.delay_runs; ++run) {
                    LoopOptions lo;
                    lo.detect = "run_test";
                    const RunResult rr =
                        run_closed_loop(noisy_hover(kNoiseLevels[level]),
                                        options.seed + static_cast<std::uint64_t>(run), config, lo);
                    if (rr.detected_s && rr.onset_s) {
                        sum += *rr.detected_s - *rr.onset_s;
                        ++c.detected[level];
                    }
                }
                if (c.detected[level] > 0) {
                    c.delay_s[level] = sum / c.detected[level];
                }
            }
            r.candidates.push_back(c);
            if (options.progress) {
                options.progress(++done, total);
            }
        }
    }
    // Quickest at 4, then 6 sigma_R among those without a false alarm; then the widest margin.
    const auto key = [](const Candidate& c) {
        constexpr double kNever = 1e9;
        return std::make_tuple(-c.detected[0], c.delay_s[0].value_or(kNever), -c.detected[1],
                               c.delay_s[1].value_or(kNever), -c.intercept);
    };
    for (std::size_t i = 0; i < r.candidates.size(); ++i) {
        if (r.candidates[i].false_alarms != 0) {
            continue;
        }
        if (!r.chosen || key(r.candidates[i]) < key(r.candidates[*r.chosen])) {
            r.chosen = i;
        }
    }
    return r;
}

std::string fragment_json(const core::Config& base, const TuneResult& r) {
    using ojson = nlohmann::ordered_json;
    core::Config c = base;
    std::vector<std::string> comment{"cfguard tune: " + fixed(r.nominal_s, 0) +
                                     " s of nominal flight"};
    for (const auto& ch : r.channels) {
        comment.push_back(ch.channel + " NIS: mean " + fixed(ch.mean, 2) + ", 97/98/98.5/99th " +
                          fixed(ch.percentiles[0], 2) + " / " + fixed(ch.percentiles[1], 2) +
                          " / " + fixed(ch.percentiles[2], 2) + " / " +
                          fixed(ch.percentiles[3], 2) + ", " + fixed(100.0 * ch.above_chi2_99, 2) +
                          " % above 6.63");
    }
    if (r.chosen) {
        const Candidate& k = r.candidates[*r.chosen];
        if (auto* sweep = sweep_channel(c)) {
            sweep->cusum.drift = k.drift;
            sweep->threshold.intercept = k.intercept;
            sweep->arl0_s = k.arl0_s.value_or(k.nominal_s);
        }
        comment.push_back("sweep: drift " + fixed(k.drift, 2) + ", intercept " +
                          fixed(k.intercept, 1) + ": 0 false alarms, ARL0 " + arl_text(k) +
                          (r.target_shown ? "" : " (shorter than the target: fly more)") +
                          "; mean delay 4/6/8 sigma_R " + fixed(k.delay_s[0], 3) + " / " +
                          fixed(k.delay_s[1], 3) + " / " + fixed(k.delay_s[2], 3) + " s");
    } else {
        comment.push_back("no candidate was free of false alarms: the base values are kept");
    }
    ojson j;
    j["$comment"] = comment;
    ojson residual;
    residual["velocity_filter"] = {{"cutoff_hz", c.detect.residual.cutoff_hz},
                                   {"sample_hz", c.detect.residual.sample_hz}};
    residual["clear_after_ms"] = c.detect.residual.clear_after_us / 1000;
    ojson channels = ojson::object();
    for (const auto& ch : c.detect.residual.channels) {
        channels[ch.name] = {
            {"drift", ch.cusum.drift},
            {"forgetting", ch.cusum.forgetting},
            {"threshold", {{"slope", ch.threshold.slope}, {"intercept", ch.threshold.intercept}}},
            {"run_test", {{"violations", ch.violations}, {"window_ms", ch.window_us / 1000}}}};
        if (ch.arl0_s) {
            channels[ch.name]["arl0_s"] = *ch.arl0_s;
        }
    }
    residual["channels"] = channels;
    j["residual"] = residual;
    return j.dump(2) + "\n";
}

std::string tune_markdown(const TuneResult& r, const std::string& command,
                          const std::string& plot_prefix,
                          std::vector<std::pair<std::string, std::string>>& plots) {
    std::string md = "# cfguard tune\n\n`" + command + "`: " + fixed(r.nominal_s, 0) +
                     " s of nominal flight.\n\n## NIS per channel (thesis Table 5.4, Fig. 4.9)\n\n";
    md += "| channel | updates | mean | 97th | 98th | 98.5th | 99th | above 6.63 |\n";
    md += "|---|---|---|---|---|---|---|---|\n";
    for (const auto& c : r.channels) {
        md += "| " + c.channel + " | " + std::to_string(c.samples) + " | " + fixed(c.mean, 2) +
              " | " + fixed(c.percentiles[0], 2) + " | " + fixed(c.percentiles[1], 2) + " | " +
              fixed(c.percentiles[2], 2) + " | " + fixed(c.percentiles[3], 2) + " | " +
              fixed(100.0 * c.above_chi2_99, 2) + " % |\n";
    }
    md +=
        "\nFor a consistent filter the NIS is χ²₁: 97/98/98.5/99th percentiles 4.71 / 5.41 / "
        "5.92 / 6.63, 1 % above 6.63.\n\n";
    md += "## Sweep CUSUM candidates: false alarms and detection delay (ROC)\n\n";
    md +=
        "| drift | intercept | false alarms | ARL₀ | 4σ_R detected, delay [s] | 6σ_R | 8σ_R | |\n";
    md += "|---|---|---|---|---|---|---|---|\n";
    for (std::size_t i = 0; i < r.candidates.size(); ++i) {
        const Candidate& c = r.candidates[i];
        std::string cols;
        for (std::size_t l = 0; l < 3; ++l) {
            cols += " " + std::to_string(c.detected[l]) + ", " + fixed(c.delay_s[l], 3) + " |";
        }
        md += "| " + fixed(c.drift, 1) + " | " + fixed(c.intercept, 0) + " | " +
              std::to_string(c.false_alarms) + " | " + arl_text(c) + " |" + cols +
              (r.chosen && *r.chosen == i ? " **chosen** |" : " |") + "\n";
    }
    md +=
        "\nARL₀ is the nominal flight time per false alarm (a run-test fault of the sweep "
        "channel); with none, only its lower bound, the time flown, is known" +
        std::string(r.target_shown ? "" : " (shorter than the target here: fly more)") +
        ". Delays are from noise onset on simulated hovers.\n";
    if (!plot_prefix.empty()) {
        md += "\n## Plots\n\n";
        for (const auto& c : r.channels) {
            Chart ecdf;
            ecdf.title = c.channel + " NIS: empirical CDF";
            ecdf.x_label = "NIS";
            ecdf.y_label = "share at or below";
            ecdf.series.push_back({"ECDF", "#1f77b4", c.ecdf, false});
            Chart kde;
            kde.title = c.channel + " NIS: kernel density";
            kde.x_label = "log10 NIS";
            kde.y_label = "density";
            kde.series.push_back({"KDE", "#d62728", c.kde, false});
            for (const auto& [suffix, chart] : {std::pair{"ecdf", &ecdf}, std::pair{"kde", &kde}}) {
                const std::string file = plot_prefix + c.channel + "-" + suffix + ".svg";
                plots.emplace_back(file, render_svg(*chart));
                const auto slash = file.find_last_of('/');
                md += "![" + c.channel + " " + suffix + "](" +
                      (slash == std::string::npos ? file : file.substr(slash + 1)) + ")\n";
            }
        }
    }
    return md;
}

}  // namespace cfguard::evaluate

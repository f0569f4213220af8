// SPDX-License-Identifier: Apache-2.0
#include "cfguard/evaluate/closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string_view>

#include "cfguard/core/arbiter.hpp"
#include "cfguard/core/detector_engine.hpp"
#include "cfguard/core/drag_observer.hpp"
#include "cfguard/core/host_residual.hpp"
#include "cfguard/core/unbalance_ekf.hpp"
#include "cfguard/sim/simulator.hpp"

namespace cfguard::evaluate {
namespace {

using gateway::sim::FaultInjection;
using gateway::sim::Simulator;
using gateway::sim::SupervisorState;
using gateway::sim::UpdateRecord;

std::array<double, 3> to_array(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

double seconds(std::int64_t t_us) { return static_cast<double>(t_us) / 1e6; }

constexpr std::int64_t kUnbalanceReportUs = 100000;  // the verdict is read at 10 Hz
const std::vector<UpdateRecord> kNoUpdates;

/// The fault events and decisions of one vehicle, folded into a RunResult as they come.
class Observer {
public:
    Observer(const LoopOptions& options, RunResult& r) : options_(options), r_(r) {}

    void on_fault(double t_s, std::string_view kind, std::optional<double> onset) {
        if (!r_.first_fault_s) {
            r_.first_fault_s = t_s;
            r_.first_fault_kind = std::string(kind);
        }
        if (!r_.detect_kind_s && kind == options_.detect) {
            r_.detect_kind_s = t_s;
        }
        if (!onset || t_s < *onset) {
            r_.false_alarm = true;
        } else if (!r_.detected_s && kind == options_.detect) {
            r_.detected_s = t_s;
        }
    }

private:
    const LoopOptions& options_;
    RunResult& r_;
};

}  // namespace

RunResult run_closed_loop(const gateway::sim::Scenario& scenario, std::uint64_t seed,
                          const core::Config& config, const LoopOptions& options) {
    gateway::sim::Scenario flown = scenario;
    std::erase_if(flown.faults, [](const FaultInjection& f) {
        return f.type == FaultInjection::Type::kOverride;
    });
    Simulator sim(flown, seed);
    core::DetectorEngine engine(config.detect);
    core::ArbiterBank arbiter(config.arbiter);
    std::optional<core::UnbalanceBank> unbalance;
    if (options.unbalance) {
        unbalance.emplace(config.unbalance, kUnbalanceReportUs);
    }

    RunResult r;
    r.seed = seed;
    Observer observer(options, r);
    const std::string_view vehicle = flown.vehicle;
    std::vector<core::DetectionEvent> events;
    std::vector<core::ArbiterBank::Output> decisions;
    std::vector<core::UnbalanceBank::Report> reports;
    std::array<double, 4> latest_unbalance{};
    int verdict = 0;
    double verdict_since_s = 0.0;
    core::Action sent = core::Action::kNone;
    SupervisorState previous_state = sim.supervisor_state();
    const auto end_us = static_cast<std::int64_t>(std::llround(flown.duration_s * 1e6));
    std::uint64_t tick = 0;
    // What the gateway does for a running plan while positions are lost: x-y velocity setpoints
    // corrected by the accelerometer's velocity, re-sent at 20 Hz (docs/arbiter.md).
    core::DragVelocityObserver velocity(config.velocity_observer);
    std::optional<core::PlanCorrector> correction;  // for the override running
    // A stock vehicle's sweep channel, predicted as the gateway predicts it from the log (the
    // log's floats; the variances' half floats are not modelled).
    std::optional<core::HostResidualStream> host;
    std::vector<core::HostSweepUpdate> predicted;
    if (options.stock) {
        host.emplace(
            std::array<std::optional<core::BaseStation>, 2>{sim.stations()[0], sim.stations()[1]});
    }
    const auto logged = [](double v) { return static_cast<double>(static_cast<float>(v)); };
    const auto logged_angles = [&] {
        return std::array<double, core::kLoggedAngles>{
            logged(sim.raw_angle(0, 0)), logged(sim.raw_angle(0, 1)), logged(sim.raw_angle(1, 0)),
            logged(sim.raw_angle(1, 1))};
    };
    core::LoggedAngleFreshness freshness;  // stock mode: which stations' logged angles moved

    // Fault events go to the arbiter at their own time, then to the observer.
    const auto forward_events = [&] {
        for (const core::DetectionEvent& e : events) {
            if (e.type != core::EventType::kFault) {
                continue;
            }
            const std::string_view kind = core::to_string(e.kind);
            arbiter.process_fault(e.t_us, vehicle, kind, e.active, decisions);
            if (e.active) {
                observer.on_fault(seconds(e.t_us), kind, sim.fault_onset_s());
            }
        }
        events.clear();
    };

    while (sim.t_us() < end_us) {
        sim.step(nullptr, nullptr);
        ++tick;
        const std::int64_t t = sim.t_us();
        // A stock vehicle streams no updates: its sweep channel is predicted below.
        for (const UpdateRecord& u : options.stock ? kNoUpdates : sim.updates()) {
            const bool sweep = u.channel == UpdateRecord::Channel::kSweep;
            engine.process(core::UpdateSample{t, vehicle, sweep ? "sweep" : "heading", u.innovation,
                                              u.variance, std::nullopt, false, u.basestation},
                           events);
            if (sweep && options.trace && u.variance > 0.0) {
                r.sweep_nis.push_back(
                    {seconds(t), static_cast<float>(u.innovation * u.innovation / u.variance)});
            }
        }
        forward_events();
        // As the gateway: an accepted sweep update is a position reaching the filter.
        if (!options.stock &&
            std::any_of(sim.updates().begin(), sim.updates().end(), [](const UpdateRecord& u) {
                return u.channel == UpdateRecord::Channel::kSweep;
            })) {
            velocity.on_position_update(t);
        }
        velocity.on_accelerometer(t, to_array(sim.imu().acc_mps2()));
        if (tick % 10 == 0) {  // state at 100 Hz, as the simulator's state lines
            const auto vel = to_array(sim.ekf().velocity_world());
            const auto pos = to_array(sim.ekf().position());
            core::StateSample state{t, vehicle, vel, pos, sim.flying()};
            if (options.stock) {
                state.bs_active = sim.basestations_active();
                state.lighthouse_deck = flown.decks >= 1;
                state.stations_fresh = freshness.on_sample(logged_angles());
            }
            engine.process(state, events);
            forward_events();
            if (host) {
                core::LoggedEstimate e;
                e.pos_m = {logged(pos[0]), logged(pos[1]), logged(pos[2])};
                e.vel_mps = {logged(vel[0]), logged(vel[1]), logged(vel[2])};
                e.att = sim.ekf().attitude();
                const auto& p = sim.ekf().covariance();
                e.var_pos_m2 = {logged(p(0, 0)), logged(p(1, 1)), logged(p(2, 2))};
                predicted.clear();
                host->on_sample(t, logged_angles(), e, predicted);
                for (const auto& u : predicted) {
                    core::UpdateSample s{
                        t,           vehicle, "sweep", u.residual.innovation, u.residual.variance,
                        std::nullopt};
                    s.predicted = true;
                    engine.process(s, events);
                    if (options.trace) {
                        r.sweep_nis.push_back(
                            {seconds(t),
                             static_cast<float>(u.residual.innovation * u.residual.innovation /
                                                u.residual.variance)});
                    }
                }
                forward_events();
            }
            const Eigen::Vector3d rpy = gateway::sim::euler_deg(sim.ekf().attitude());
            velocity.on_state(t, vel, to_array(rpy * (std::numbers::pi / 180.0)));
            arbiter.process_state(
                t, vehicle,
                {vel, pos, sim.flying(), sim.tumbled(), sim.thrust_command(), {rpy.x(), rpy.y()}},
                decisions);
            if (options.trace) {
                r.trace.push_back(
                    {seconds(t), to_array(sim.quadrotor().state().pos_m), pos, latest_unbalance});
            }
        }
        // The deck check: the extension's live count at 2 Hz; stock firmware's boot count once
        // and the Flow deck's ranger at 10 Hz (the gateway's values block).
        if (tick % 500 == 0 && (!options.stock || tick == 500)) {
            engine.process(core::DeckSample{t, vehicle, options.stock ? flown.decks : sim.decks()},
                           events);
            forward_events();
        }
        if (options.stock && flown.decks >= 2 && tick % 100 == 0) {
            engine.process(core::VarSample{t, vehicle, "range.zrange", sim.range_mm()}, events);
            forward_events();
        }
        if (unbalance && tick % 2 == 0) {
            const auto acc = to_array(sim.imu().acc_raw_mps2());
            unbalance->process(t, vehicle, acc, sim.quadrotor().pwm(), reports);
            for (const auto& rep : reports) {
                latest_unbalance = rep.estimate.unbalance_mg_mm;
                if (rep.estimate.damaged != verdict) {
                    verdict = rep.estimate.damaged;
                    verdict_since_s = seconds(rep.t_us);
                }
            }
            reports.clear();
        }
        // The arbiter's decisions reach the supervisor before the next tick.
        for (const auto& d : decisions) {
            const core::Action a = d.decision.action;
            if (a >= core::Action::kLevelout && a != sent) {
                sent = a;
                if (sim.command_override(a, d.decision.reason, d.decision.plan) && !r.override_s) {
                    if (!options.stock) {  // stock firmware: no position-update times
                        correction.emplace(d.decision.plan, 1);  // no message is lost here
                    }
                    r.override_s = seconds(t);
                    r.override_action = std::string(core::kActionNames[static_cast<int>(a)]);
                    r.override_reason = d.decision.reason;
                    r.v_true_override_mps = to_array(sim.quadrotor().state().vel_mps);
                    r.v_est_override_mps = to_array(sim.ekf().velocity_world());
                }
            }
        }
        decisions.clear();
        if (correction && tick % 50 == 0 &&
            correction->step(velocity) != core::PlanCorrector::Send::kNothing) {
            sim.retarget_override(correction->setpoints().levelout,
                                  correction->setpoints().descent);
        }

        const SupervisorState state = sim.supervisor_state();
        if (previous_state == SupervisorState::kLevelout && state != SupervisorState::kLevelout &&
            !r.levelout_end_s) {
            r.levelout_end_s = seconds(t);
            r.v_true_levelout_mps = sim.quadrotor().state().vel_mps.norm();
            r.v_est_levelout_mps = sim.ekf().velocity_world().norm();
        }
        previous_state = state;
        const auto& summary = sim.summary();
        if (summary.landed_at_s && seconds(t) >= *summary.landed_at_s + options.after_touchdown_s) {
            break;
        }
    }

    const auto& summary = sim.summary();
    r.end_s = seconds(sim.t_us());
    r.onset_s = sim.fault_onset_s();
    r.landed_s = summary.landed_at_s;
    r.touchdown_mps = summary.touchdown_mps;
    r.crashed = summary.crashed;
    r.ground_distance_m = summary.ground_distance_m;
    r.ground_distance_from_loss_m = summary.ground_distance_from_loss_m;
    if (unbalance) {
        for (const auto& rep : unbalance->final_estimates()) {
            r.unbalance_damaged = rep.estimate.damaged;
            r.unbalance_mg_mm = rep.estimate.unbalance_mg_mm;
        }
        if (options.detect == "unbalance" && verdict != 0) {
            // Detected from the moment the verdict last changed to the propeller it ends on.
            r.detected_s = verdict_since_s;
            r.detect_kind_s = verdict_since_s;
        }
    }
    return r;
}

}  // namespace cfguard::evaluate

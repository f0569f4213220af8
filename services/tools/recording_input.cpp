// SPDX-License-Identifier: Apache-2.0
#include "recording_input.hpp"

#include <map>

#include "cfguard/dds/dds.hpp"
#include "cfguard/wire/wire.hpp"

namespace cfguard::svc {
namespace {

constexpr std::int64_t kReorderWindowUs = 2000000;

/// Records of one vehicle, released in vehicle-time order once nothing older can still come.
class Reorder {
public:
    Reorder(const std::function<void(const InputRecord&)>& f, RecordingInputStats& stats)
        : f_(f), stats_(stats) {}
    void push(InputRecord r) {
        auto& q = pending_[r.vehicle];
        const std::int64_t t = r.t_us;
        q.emplace(t, std::move(r));
        while (!q.empty() && q.begin()->first <= t - kReorderWindowUs) {
            hand_on(q.begin()->second);
            q.erase(q.begin());
        }
    }
    void flush() {
        for (auto& [vehicle, q] : pending_) {
            for (const auto& [t, r] : q) {
                hand_on(r);
            }
            q.clear();
        }
    }

private:
    void hand_on(const InputRecord& r) {
        ++stats_.records;
        f_(r);
    }
    const std::function<void(const InputRecord&)>& f_;
    RecordingInputStats& stats_;
    std::map<std::string, std::multimap<std::int64_t, InputRecord>> pending_;
};

template <class T, std::size_t N, std::size_t M>
void copy_into(const std::array<T, N>& from, std::array<double, M>& to) {
    static_assert(N == M);
    for (std::size_t i = 0; i < N; ++i) {
        to[i] = static_cast<double>(from[i]);
    }
}

}  // namespace

std::optional<std::string> for_each_input(const recorder::RecordingReader& reader,
                                          const std::string& vehicle,
                                          const std::set<InputRecord::Type>& types,
                                          const std::function<void(const InputRecord&)>& f,
                                          RecordingInputStats& stats) {
    using Type = InputRecord::Type;
    Reorder reorder(f, stats);
    const auto wanted = [&](Type t) { return types.count(t) != 0; };
    const auto decode = [&](const recorder::RecordedSample& s, auto& m) {
        if (dds::from_cdr(s.cdr.data(), s.cdr.size(), m)) {
            return true;
        }
        ++stats.undecodable;
        return false;
    };
    auto error = reader.for_each(
        [&](const recorder::RecordedSample& s) {
            ++stats.samples;
            InputRecord r;
            r.vehicle = s.vehicle;
            if (s.topic == dds::topic::kState && wanted(Type::kState)) {
                msg::State m;
                if (decode(s, m)) {
                    r.type = Type::kState;
                    r.t_us = m.t_us();
                    copy_into(m.vel_mps(), r.vel);
                    copy_into(m.pos_m(), r.pos);
                    r.flying = m.flying();
                    r.tumbled = m.tumbled();
                    r.thrust = m.thrust();
                    copy_into(m.rpy_deg(), r.rpy);
                    if (m.bs_active_valid()) {
                        r.bs_active = m.bs_active();
                        r.lighthouse_deck = m.lighthouse_deck();
                    }
                    if (m.stations_fresh_valid()) {
                        r.stations_fresh = m.stations_fresh();
                    }
                    reorder.push(std::move(r));
                }
            } else if (s.topic == dds::topic::kInnovation && wanted(Type::kUpdate)) {
                msg::InnovationBatch m;
                if (decode(s, m)) {
                    for (const auto& u : m.updates()) {
                        InputRecord x;
                        x.type = Type::kUpdate;
                        x.vehicle = s.vehicle;
                        x.t_us = u.t_us();
                        x.name = wire::name(u.channel());
                        x.sensor = u.sensor();
                        x.basestation = u.basestation();
                        x.has_basestation = wire::from_station(u.channel());
                        if (u.has_residual()) {
                            x.innovation = u.epsilon();
                            x.variance = u.variance();
                        } else {
                            x.nis = u.nis();
                        }
                        x.predicted = u.predicted();
                        reorder.push(std::move(x));
                    }
                }
            } else if (s.topic == dds::topic::kImu && wanted(Type::kImu)) {
                msg::ImuBatch m;
                if (decode(s, m)) {
                    for (const auto& i : m.samples()) {
                        InputRecord x;
                        x.type = Type::kImu;
                        x.vehicle = s.vehicle;
                        x.t_us = i.t_us();
                        copy_into(i.acc_mps2(), x.acc);
                        copy_into(i.gyro_dps(), x.gyro);
                        copy_into(i.pwm(), x.pwm);
                        reorder.push(std::move(x));
                    }
                }
            } else if (s.topic == dds::topic::kDecks && wanted(Type::kDecks)) {
                msg::Decks m;
                if (decode(s, m)) {
                    r.type = Type::kDecks;
                    r.t_us = m.t_us();
                    r.count = m.count();
                    reorder.push(std::move(r));
                }
            } else if (s.topic == dds::topic::kValues && wanted(Type::kVar)) {
                msg::NamedValues m;
                if (decode(s, m)) {
                    for (const auto& v : m.values()) {
                        InputRecord x;
                        x.type = Type::kVar;
                        x.vehicle = s.vehicle;
                        x.t_us = m.t_us();
                        x.name = v.name().c_str();
                        x.value = v.value();
                        reorder.push(std::move(x));
                    }
                }
            } else if (s.topic == dds::topic::kFault && wanted(Type::kFault)) {
                msg::FaultEvent m;
                if (decode(s, m)) {
                    r.type = Type::kFault;
                    r.t_us = m.t_us();
                    r.name = m.kind().c_str();
                    r.active = m.active();
                    reorder.push(std::move(r));
                }
            }
            return true;
        },
        vehicle);
    reorder.flush();
    return error;
}

}  // namespace cfguard::svc

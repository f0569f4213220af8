// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace cfguard::svc {

/// One line of the `cfguard detect` input (docs/detect.md), decoded but not yet validated
/// numerically: non-finite values travel on to the engine, which rejects and counts them.
struct InputRecord {
    enum class Type { kState, kUpdate, kDecks, kVar, kFault, kImu, kSweep };
    Type type = Type::kState;
    std::int64_t t_us = 0;
    std::string vehicle;
    std::string name;  // channel (update), variable name (var) or fault kind (fault)
    std::array<double, 3> vel{};
    std::array<double, 3> pos{};
    std::optional<bool> flying;
    bool tumbled = false;
    std::optional<double> thrust;            // state: the commanded thrust (PWM ratio), optional
    std::array<double, 3> rpy{};             // state: roll, pitch, yaw estimate [deg], optional
    std::optional<std::uint16_t> bs_active;  // state: stock firmware's lighthouse.bsActive
    bool lighthouse_deck = false;            // state: the vehicle carries a Lighthouse deck
    std::optional<std::uint16_t> stations_fresh;  // state: stations 0/1 whose angles moved
    bool active = false;                          // fault
    std::array<double, 3> acc{};                  // imu [m/s^2]
    std::array<double, 3> gyro{};                 // imu [deg/s], optional
    std::array<double, 4> pwm{};  // imu: motor PWM ratios m1..m4, optional (absent: NaN)
    double innovation = 0.0;
    double variance = 1.0;
    std::optional<double> nis;
    bool predicted = false;  // update: a stock vehicle's host residual (UpdateSample::predicted)
    int sensor = 0;          // update: photodiode and base station, carried from recordings
    int basestation = 0;     // (the JSON reader reads the station of an update where given);
    int sweep = 0;           // sweep: photodiode, base station, sweep 0/1, angle [rad] in `value`
    bool has_basestation = false;  // update: `basestation` is its station (UpdateSample)
    std::int64_t count = 0;
    double value = 0.0;
};

/// An update record's base station, for UpdateSample::basestation.
inline std::optional<int> station_of(const InputRecord& r) {
    return r.has_basestation ? std::optional<int>(r.basestation) : std::nullopt;
}

enum class InputError {
    kNone,
    kMalformedJson,
    kNotObject,
    kMissingField,
    kWrongType,
    kUnknownType,
    kBadName,
};
inline constexpr std::array<std::string_view, 7> kInputErrorNames{
    "", "malformed_json", "not_object", "missing_field", "wrong_type", "unknown_type", "bad_name"};

/// Vehicle, channel and variable names: 1 to kMaxNameLength printable ASCII, no spaces.
inline constexpr std::size_t kMaxNameLength = 64;
bool is_valid_name(std::string_view s);
/// `s` as a JSON string, quotes included: escaped, and bytes that are not UTF-8 replaced, so a
/// name taken from a file or a line can be written into a JSON line safely.
std::string json_string(std::string_view s);

/// Decodes one JSON line into `out` (reused between calls). On error, `detail` says which field
/// and why. Unknown keys are ignored so that later exports can add fields. A JSON null where a
/// number belongs reads as NaN (writers that cannot print NaN write null), and is then rejected
/// as non-finite. A line without "type" whose "event" is "fault" (an event of `cfguard detect`)
/// reads as a fault input. Never throws.
InputError parse_input_line(std::string_view line, InputRecord& out, std::string& detail);

}  // namespace cfguard::svc

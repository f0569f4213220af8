// SPDX-License-Identifier: Apache-2.0
#include "jsonl_input.hpp"

#include <algorithm>
#include <limits>
#include <nlohmann/json.hpp>

namespace cfguard::svc {

namespace {

using nlohmann::json;

struct Fields {
    const json& obj;
    std::string& detail;

    const json* find(const char* key) const {
        const auto it = obj.find(key);
        return it == obj.end() ? nullptr : &*it;
    }
    InputError missing(const char* key) const {
        detail = std::string("missing \"") + key + "\"";
        return InputError::kMissingField;
    }
    InputError wrong(const char* key, const char* expected) const {
        detail = std::string("\"") + key + "\" must be " + expected;
        return InputError::kWrongType;
    }
    InputError number(const char* key, double& out) const {
        const json* j = find(key);
        if (j == nullptr) {
            return missing(key);
        }
        if (j->is_null()) {
            out = std::numeric_limits<double>::quiet_NaN();
            return InputError::kNone;
        }
        if (!j->is_number()) {
            return wrong(key, "a number");
        }
        out = j->get<double>();
        return InputError::kNone;
    }
    InputError integer(const char* key, std::int64_t& out) const {
        const json* j = find(key);
        if (j == nullptr) {
            return missing(key);
        }
        if (!j->is_number_integer() ||
            (j->is_number_unsigned() &&
             j->get<std::uint64_t>() >
                 static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))) {
            return wrong(key, "an integer");
        }
        out = j->get<std::int64_t>();
        return InputError::kNone;
    }
    template <std::size_t N>
    InputError numbers(const char* key, std::array<double, N>& out) const {
        static_assert(N == 3 || N == 4);
        const char* expected = N == 3 ? "an array of 3 numbers" : "an array of 4 numbers";
        const json* j = find(key);
        if (j == nullptr) {
            return missing(key);
        }
        if (!j->is_array() || j->size() != N) {
            return wrong(key, expected);
        }
        for (std::size_t i = 0; i < N; ++i) {
            const json& e = (*j)[i];
            if (e.is_null()) {
                out[i] = std::numeric_limits<double>::quiet_NaN();
            } else if (e.is_number()) {
                out[i] = e.get<double>();
            } else {
                return wrong(key, expected);
            }
        }
        return InputError::kNone;
    }
    InputError flag(const char* key, bool& out, bool required) const {
        const json* j = find(key);
        if (j == nullptr) {
            return required ? missing(key) : InputError::kNone;
        }
        if (!j->is_boolean()) {
            return wrong(key, "true or false");
        }
        out = j->get<bool>();
        return InputError::kNone;
    }
    InputError name(const char* key, std::string& out) const {
        const json* j = find(key);
        if (j == nullptr) {
            return missing(key);
        }
        if (!j->is_string()) {
            return wrong(key, "a string");
        }
        const auto& s = j->get_ref<const std::string&>();
        if (!is_valid_name(s)) {
            detail = std::string("\"") + key + "\" must be 1 to 64 printable ASCII characters";
            return InputError::kBadName;
        }
        out = s;
        return InputError::kNone;
    }
};

#define CFGUARD_TRY(expr)                       \
    do {                                        \
        const InputError e_ = (expr);           \
        if (e_ != InputError::kNone) return e_; \
    } while (false)

}  // namespace

InputError parse_input_line(std::string_view line, InputRecord& out, std::string& detail) {
    detail.clear();
    const json obj = json::parse(line.begin(), line.end(), nullptr, false);
    if (obj.is_discarded()) {
        detail = "not valid JSON";
        return InputError::kMalformedJson;
    }
    if (!obj.is_object()) {
        detail = "a line must be a JSON object";
        return InputError::kNotObject;
    }
    const Fields f{obj, detail};
    CFGUARD_TRY(f.integer("t_us", out.t_us));
    CFGUARD_TRY(f.name("vehicle", out.vehicle));
    const json* type = f.find("type");
    if (type == nullptr) {
        // cfguard detect's own fault events are fault inputs too, so its output can be piped on.
        const json* event = f.find("event");
        if (event != nullptr && event->is_string() &&
            event->get_ref<const std::string&>() == "fault") {
            out.type = InputRecord::Type::kFault;
            CFGUARD_TRY(f.name("kind", out.name));
            CFGUARD_TRY(f.flag("active", out.active, true));
            return InputError::kNone;
        }
        return f.missing("type");
    }
    if (!type->is_string()) {
        return f.wrong("type", "a string");
    }
    const auto& t = type->get_ref<const std::string&>();
    if (t == "update") {
        out.type = InputRecord::Type::kUpdate;
        CFGUARD_TRY(f.name("channel", out.name));
        if (f.find("nis") != nullptr) {
            double eta = 0.0;
            CFGUARD_TRY(f.number("nis", eta));
            out.nis = eta;
        } else {
            out.nis.reset();
            CFGUARD_TRY(f.number("innovation", out.innovation));
            CFGUARD_TRY(f.number("variance", out.variance));
        }
        out.predicted = false;
        CFGUARD_TRY(f.flag("predicted", out.predicted, false));
        out.has_basestation = f.find("basestation") != nullptr;
        if (out.has_basestation) {
            std::int64_t bs = 0;
            CFGUARD_TRY(f.integer("basestation", bs));
            // Outside 0..15 it names no station the engine watches: kept, and ignored there.
            out.basestation = static_cast<int>(std::clamp<std::int64_t>(bs, -1, 1000));
        }
    } else if (t == "state") {
        out.type = InputRecord::Type::kState;
        CFGUARD_TRY(f.numbers("vel", out.vel));
        if (f.find("pos") != nullptr) {
            CFGUARD_TRY(f.numbers("pos", out.pos));
        } else {
            out.pos = {0.0, 0.0, 0.0};
        }
        out.flying.reset();
        if (f.find("flying") != nullptr) {
            bool flying = false;
            CFGUARD_TRY(f.flag("flying", flying, true));
            out.flying = flying;
        }
        out.tumbled = false;
        CFGUARD_TRY(f.flag("tumbled", out.tumbled, false));
        out.thrust.reset();
        if (f.find("thrust") != nullptr) {
            double thrust = 0.0;
            CFGUARD_TRY(f.number("thrust", thrust));
            out.thrust = thrust;
        }
        out.rpy = {0.0, 0.0, 0.0};
        if (f.find("rpy") != nullptr) {
            CFGUARD_TRY(f.numbers("rpy", out.rpy));
        }
        // Optional bit fields, each with the bits it may have.
        const auto bits = [&](const char* key, std::int64_t max, const char* what,
                              std::optional<std::uint16_t>& into) {
            into.reset();
            if (f.find(key) == nullptr) {
                return InputError::kNone;
            }
            std::int64_t v = 0;
            CFGUARD_TRY(f.integer(key, v));
            if (v < 0 || v > max) {
                detail = "\"" + std::string(key) + "\" must be " + what;
                return InputError::kWrongType;
            }
            into = static_cast<std::uint16_t>(v);
            return InputError::kNone;
        };
        CFGUARD_TRY(bits("bs_active", 0xFFFF, "a 16-bit field (0..65535)", out.bs_active));
        out.lighthouse_deck = false;
        CFGUARD_TRY(f.flag("lighthouse_deck", out.lighthouse_deck, false));
        CFGUARD_TRY(
            bits("stations_fresh", 0b11, "bits of stations 0 and 1 (0..3)", out.stations_fresh));
    } else if (t == "decks") {
        out.type = InputRecord::Type::kDecks;
        CFGUARD_TRY(f.integer("count", out.count));
    } else if (t == "var") {
        out.type = InputRecord::Type::kVar;
        CFGUARD_TRY(f.name("name", out.name));
        CFGUARD_TRY(f.number("value", out.value));
    } else if (t == "fault") {
        out.type = InputRecord::Type::kFault;
        CFGUARD_TRY(f.name("kind", out.name));
        CFGUARD_TRY(f.flag("active", out.active, true));
    } else if (t == "imu") {
        out.type = InputRecord::Type::kImu;
        CFGUARD_TRY(f.numbers("acc", out.acc));
        // Optional: a real flight's log has no motor outputs; NaN keeps them out of the
        // unbalance estimator, which counts them as non-finite.
        out.pwm.fill(std::numeric_limits<double>::quiet_NaN());
        if (f.find("pwm") != nullptr) {
            CFGUARD_TRY(f.numbers("pwm", out.pwm));
        }
        out.gyro = {0.0, 0.0, 0.0};
        if (f.find("gyro") != nullptr) {
            CFGUARD_TRY(f.numbers("gyro", out.gyro));
        }
    } else if (t == "sweep") {
        out.type = InputRecord::Type::kSweep;
        std::int64_t bs = 0;
        std::int64_t sensor = 0;
        std::int64_t sweep = 0;
        CFGUARD_TRY(f.integer("basestation", bs));
        CFGUARD_TRY(f.integer("sensor", sensor));
        CFGUARD_TRY(f.integer("sweep", sweep));
        CFGUARD_TRY(f.number("angle", out.value));
        // Out-of-range indices are the estimator's to reject and count; these only bound them.
        const auto small = [](std::int64_t v) {
            return static_cast<int>(std::clamp<std::int64_t>(v, -1, 1000));
        };
        out.basestation = small(bs);
        out.sensor = small(sensor);
        out.sweep = small(sweep);
    } else {
        detail = "unknown type \"" + t.substr(0, 32) +
                 "\" (state, update, decks, var, fault, imu, sweep)";
        return InputError::kUnknownType;
    }
    return InputError::kNone;
}

std::string json_string(std::string_view s) {
    return json(std::string(s)).dump(-1, ' ', false, json::error_handler_t::replace);
}

bool is_valid_name(std::string_view s) {
    return !s.empty() && s.size() <= kMaxNameLength &&
           std::all_of(s.begin(), s.end(), [](char c) { return c > ' ' && c < 127; });
}

}  // namespace cfguard::svc

// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <algorithm>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "cfguard/core/config_json.hpp"

namespace cfguard::core {

/// Walks a JSON document for a strict parser, remembering the first error with its JSON
/// pointer: objects with allowed keys only, typed and ranged numbers, integers, booleans and
/// names. Used by every cfguard file format (config, scenarios).
class JsonReader;
using StrictJson = nlohmann::ordered_json;

inline constexpr std::int64_t kMaxDurationMs = 3600000;  // one hour bounds every duration
inline constexpr std::size_t kMaxNameLength = 64;

inline std::string describe_json(const StrictJson& j) {
    std::string s = j.dump();
    if (s.size() > 40) {
        s = s.substr(0, 37) + "...";
    }
    return std::string(j.type_name()) + " " + s;
}

inline std::string format_number(double v) {
    std::string s = StrictJson(v).dump();
    return s;
}

class JsonReader {
public:
    using json = StrictJson;  // keeps object keys in document order

    /// Parses a document; a syntax error sets `error` with its line and column.
    static std::optional<json> parse(std::string_view text, ConfigError& error) {
        try {
            return json::parse(text.begin(), text.end());
        } catch (const json::parse_error& e) {
            // Translate the byte offset into a line and column a person can find.
            const auto byte = std::min<std::size_t>(e.byte, text.size());
            std::size_t line = 1;
            std::size_t col = 1;
            for (std::size_t i = 0; i + 1 < byte; ++i) {
                if (text[i] == '\n') {
                    ++line;
                    col = 1;
                } else {
                    ++col;
                }
            }
            error = {"", "syntax error at line " + std::to_string(line) + ", column " +
                             std::to_string(col) + ": " + e.what()};
            return std::nullopt;
        } catch (const json::exception& e) {
            // A number beyond a double's range (1e999) is out_of_range, not a parse_error.
            error = {"", std::string("not valid JSON: ") + e.what()};
            return std::nullopt;
        }
    }

    [[nodiscard]] bool ok() const { return !error_; }
    [[nodiscard]] const ConfigError& error() const { return *error_; }

    bool fail(const std::string& pointer, std::string reason) {
        if (!error_) {
            error_ = ConfigError{pointer, std::move(reason)};
        }
        return false;
    }

    /// j must be an object whose keys are all in `allowed`.
    bool object(const json& j, const std::string& ptr,
                std::initializer_list<std::string_view> allowed) {
        if (!j.is_object()) {
            return fail(ptr, "expected an object, got " + describe_json(j));
        }
        for (const auto& [key, value] : j.items()) {
            if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
                std::string list;
                for (const auto a : allowed) {
                    list += (list.empty() ? "" : ", ") + std::string(a);
                }
                return fail(json_pointer_append(ptr, key),
                            "unknown key \"" + key + "\" (allowed: " + list + ")");
            }
        }
        return true;
    }

    /// A number in [lo, hi] (or (lo, hi] when lo_open) if the key is present.
    bool number(const json& obj, const std::string& ptr, const char* key, double& out, double lo,
                double hi, bool lo_open = false) {
        const auto it = obj.find(key);
        if (it == obj.end()) {
            return true;
        }
        const std::string p = json_pointer_append(ptr, key);
        if (!it->is_number()) {
            return fail(p, "expected a number, got " + describe_json(*it));
        }
        const double v = it->get<double>();
        const bool below = lo_open ? v <= lo : v < lo;
        if (below || v > hi) {
            return fail(p, "must be in " + std::string(lo_open ? "(" : "[") + format_number(lo) +
                               ", " + format_number(hi) + "], got " + format_number(v));
        }
        out = v;
        return true;
    }

    bool integer(const json& obj, const std::string& ptr, const char* key, std::int64_t& out,
                 std::int64_t lo, std::int64_t hi) {
        const auto it = obj.find(key);
        if (it == obj.end()) {
            return true;
        }
        const std::string p = json_pointer_append(ptr, key);
        if (!it->is_number_integer()) {
            return fail(p, "expected an integer, got " + describe_json(*it));
        }
        if (it->is_number_unsigned() &&
            it->get<std::uint64_t>() >
                static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
            return fail(p, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                               "], got " + it->dump());
        }
        const auto v = it->get<std::int64_t>();
        if (v < lo || v > hi) {
            return fail(p, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                               "], got " + std::to_string(v));
        }
        out = v;
        return true;
    }

    bool duration_ms(const json& obj, const std::string& ptr, const char* key, std::int64_t& out_us,
                     std::int64_t lo_ms) {
        std::int64_t ms = out_us / 1000;
        if (!integer(obj, ptr, key, ms, lo_ms, kMaxDurationMs)) {
            return false;
        }
        out_us = ms * 1000;
        return true;
    }

    bool boolean(const json& obj, const std::string& ptr, const char* key, bool& out) {
        const auto it = obj.find(key);
        if (it == obj.end()) {
            return true;
        }
        if (!it->is_boolean()) {
            return fail(json_pointer_append(ptr, key),
                        "expected true or false, got " + describe_json(*it));
        }
        out = it->get<bool>();
        return true;
    }

    bool name(const json& obj, const std::string& ptr, const char* key, std::string& out,
              bool required) {
        const auto it = obj.find(key);
        const std::string p = json_pointer_append(ptr, key);
        if (it == obj.end()) {
            return required ? missing(p, key) : true;
        }
        if (!it->is_string()) {
            return fail(p, "expected a string, got " + describe_json(*it));
        }
        const auto& s = it->get_ref<const std::string&>();
        if (!valid_name(s)) {
            return fail(p, "must be 1 to 64 printable ASCII characters, got " + it->dump());
        }
        out = s;
        return true;
    }

    /// A non-empty string of any characters (a path, a program, an argument) if the key is
    /// present; a missing key is an error only when `required`.
    bool text(const json& obj, const std::string& ptr, const char* key, std::string& out,
              bool required = false) {
        const auto it = obj.find(key);
        const std::string p = json_pointer_append(ptr, key);
        if (it == obj.end()) {
            return required ? missing(p, key) : true;
        }
        if (!it->is_string() || it->get_ref<const std::string&>().empty()) {
            return fail(p, "expected a non-empty string, got " + describe_json(*it));
        }
        out = it->get<std::string>();
        return true;
    }

    /// An array of strings (empty strings allowed: an argument may be one) if the key is present.
    bool texts(const json& obj, const std::string& ptr, const char* key,
               std::vector<std::string>& out) {
        const auto it = obj.find(key);
        if (it == obj.end()) {
            return true;
        }
        const std::string p = json_pointer_append(ptr, key);
        if (!it->is_array()) {
            return fail(p, "expected an array of strings, got " + describe_json(*it));
        }
        std::vector<std::string> read;
        for (std::size_t i = 0; i < it->size(); ++i) {
            if (!(*it)[i].is_string()) {
                return fail(p + "/" + std::to_string(i),
                            "expected a string, got " + describe_json((*it)[i]));
            }
            read.push_back((*it)[i].get<std::string>());
        }
        out = std::move(read);
        return true;
    }

    /// The non-empty array under a required key, or nullptr (and the error) when it is not one.
    const json* items(const json& obj, const std::string& ptr, const char* key) {
        const auto it = obj.find(key);
        const std::string p = json_pointer_append(ptr, key);
        if (it == obj.end()) {
            missing(p, key);
            return nullptr;
        }
        if (!it->is_array() || it->empty()) {
            fail(p, "expected a non-empty array, got " + describe_json(*it));
            return nullptr;
        }
        return &*it;
    }

    /// A string that is one of `allowed` if the key is present. `allowed` is a range of names
    /// (string_view) or of {value, name} pairs, a file format's one table of its labels.
    template <class Names>
    bool one_of(const json& obj, const std::string& ptr, const char* key, std::string& out,
                const Names& allowed) {
        const auto it = obj.find(key);
        if (it == obj.end()) {
            return true;
        }
        const auto* s = it->template get_ptr<const std::string*>();
        const auto match = [&](const auto& a) { return s != nullptr && *s == label_of(a); };
        if (std::none_of(std::begin(allowed), std::end(allowed), match)) {
            std::string list;
            for (const auto& a : allowed) {
                list += (list.empty() ? "" : ", ") + std::string(label_of(a));
            }
            return fail(json_pointer_append(ptr, key),
                        "must be one of " + list + ", got " + describe_json(*it));
        }
        out = *s;
        return true;
    }

    /// one_of() for a table of {value, name} pairs: sets `out` to the value named.
    template <class Value, class Table>
    bool choice(const json& obj, const std::string& ptr, const char* key, Value& out,
                const Table& table) {
        std::string label;
        if (!one_of(obj, ptr, key, label, table)) {
            return false;
        }
        for (const auto& [value, name] : table) {
            if (name == label) {
                out = value;
            }
        }
        return true;
    }

    static bool valid_name(std::string_view s) {
        return !s.empty() && s.size() <= kMaxNameLength &&
               std::all_of(s.begin(), s.end(), [](char c) { return c > ' ' && c < 127; });
    }

    bool require(const json& obj, const std::string& ptr, const char* key) {
        if (obj.contains(key)) {
            return true;
        }
        return fail(json_pointer_append(ptr, key),
                    std::string("missing required key \"") + key + "\" for this kind of rule");
    }

private:
    bool missing(const std::string& pointer, const char* key) {
        return fail(pointer, std::string("missing required key \"") + key + "\"");
    }
    static std::string_view label_of(std::string_view name) { return name; }
    template <class Value>
    static std::string_view label_of(const std::pair<Value, std::string_view>& entry) {
        return entry.second;
    }

    std::optional<ConfigError> error_;
};

}  // namespace cfguard::core

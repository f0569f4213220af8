// SPDX-License-Identifier: Apache-2.0
#pragma once

namespace cfguard::core {

/// The outcome of one CUSUM step: the test statistic that was compared with the threshold
/// (before any reset) and whether it raised an alarm.
struct CusumStep {
    double g;
    bool alarm;
};

/// One-sided CUSUM of Page, thesis Algorithm 2:
///   g_t = max(g_{t-1} + s_t - v, 0); alarm if g_t > h > 0, then g_t = 0.
/// The threshold h is an argument of every step so that it can follow the flight (4.3).
class Cusum {
public:
    explicit Cusum(double drift) : drift_(drift) {}  // drift v [unit of s] >= 0

    CusumStep update(double s, double threshold);
    void reset() { g_ = 0.0; }
    [[nodiscard]] double g() const { return g_; }

private:
    double drift_;
    double g_ = 0.0;
};

struct CusumRlsConfig {
    double drift = 2.0;        // v [unit of y] >= 0
    double forgetting = 0.95;  // lambda [-] in [0, 1]; 1 keeps theta constant between alarms

    bool operator==(const CusumRlsConfig&) const = default;
};

/// CUSUM with a recursive-least-squares mean, thesis Algorithm 3:
///   theta_t = lambda theta_{t-1} + (1 - lambda) y_t;  s_t = y_t - theta_t;
///   g_t = max(g_{t-1} + s_t - v, 0);  alarm if g_t > h, then g_t = 0 and theta_t = y_t.
/// theta starts at 0. With lambda = 1 the steps equal Algorithm 2 on s_t = y_t up to the first
/// alarm; after it theta holds the alarming sample (the reset rule of Algorithm 3).
class CusumRls {
public:
    explicit CusumRls(const CusumRlsConfig& config) : config_(config) {}

    CusumStep update(double y, double threshold) {
        theta_ = config_.forgetting * theta_ + (1.0 - config_.forgetting) * y;
        const double s = y - theta_;
        const double g = g_ + s - config_.drift;
        g_ = g > 0.0 ? g : 0.0;
        if (g_ > threshold) {
            const double fired = g_;
            g_ = 0.0;
            theta_ = y;
            return {fired, true};
        }
        return {g_, false};
    }
    void reset() {
        g_ = 0.0;
        theta_ = 0.0;
    }
    [[nodiscard]] double g() const { return g_; }
    [[nodiscard]] double theta() const { return theta_; }

private:
    CusumRlsConfig config_;
    double theta_ = 0.0;
    double g_ = 0.0;
};

}  // namespace cfguard::core

// SPDX-License-Identifier: Apache-2.0
// cfguard tune: the NIS statistics against the chi-square(1) distribution a consistent filter
// gives, the candidates' false alarms and the choice, and a fragment the config parser reads.
#include <gtest/gtest.h>

#include <random>

#include "cfguard/evaluate/tune.hpp"

namespace cfguard::evaluate {
namespace {

/// A flying vehicle at rest whose every update has a standard normal innovation and unit
/// variance: NIS ~ chi-square(1). `bursts` outlier-normal-outlier triples of NIS 400.
NominalStream synthetic(std::uint64_t seed, int seconds, int bursts) {
    NominalStream s;
    s.source = "synthetic";
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> unit(0.0, 1.0);
    int burst_at = 0;
    for (std::int64_t t = 0; t < seconds * 1000000LL; t += 2500) {  // 400 updates/s
        double e = unit(rng);
        const std::int64_t second = t / 1000000;
        if (burst_at < bursts && second == 2 + 3 * burst_at && t % 1000000 < 7500) {
            e = (t % 1000000) / 2500 == 1 ? 0.0 : 20.0;  // 400, 0, 400
            burst_at += (t % 1000000) == 5000 ? 1 : 0;
        }
        s.samples.emplace_back(NominalStream::Update{t, "sweep", e, 1.0, std::nullopt});
        if (t % 10000 == 0) {
            s.samples.emplace_back(NominalStream::State{t, {0, 0, 0}, {0, 0, 1}, true});
            s.duration_s += 0.01;
        }
    }
    return s;
}

TEST(Tune, NisOfAConsistentFilterHasTheChiSquareQuantiles) {
    TuneOptions o;
    o.drifts = {2.0};
    o.intercepts = {30.0};
    o.delay_runs = 1;
    const TuneResult r = tune(core::default_config(), {synthetic(1, 500, 0)}, o);
    ASSERT_EQ(r.channels.size(), 1U);
    const ChannelNis& c = r.channels[0];
    EXPECT_EQ(c.samples, 200000U);
    EXPECT_NEAR(c.mean, 1.0, 0.02);
    // chi-square(1) quantiles (tables): 97 % 4.709, 98 % 5.412, 98.5 % 5.916, 99 % 6.635.
    EXPECT_NEAR(c.percentiles[0], 4.709, 0.12);
    EXPECT_NEAR(c.percentiles[1], 5.412, 0.15);
    EXPECT_NEAR(c.percentiles[2], 5.916, 0.18);
    EXPECT_NEAR(c.percentiles[3], 6.635, 0.2);
    EXPECT_NEAR(c.above_chi2_99, 0.01, 0.001);
    ASSERT_EQ(c.ecdf.size(), 200U);
    EXPECT_DOUBLE_EQ(c.ecdf.back().second, 1.0);
    // The density of log10 of a chi-square(1) variable peaks near log10(1) = 0 (its mode is
    // at 1: d/dy of the density of y = log10 x vanishes where x = 1).
    ASSERT_FALSE(c.kde.empty());
    const auto peak =
        std::max_element(c.kde.begin(), c.kde.end(),
                         [](const auto& a, const auto& b) { return a.second < b.second; });
    EXPECT_NEAR(peak->first, 0.0, 0.15);
    EXPECT_NEAR(r.nominal_s, 500.0, 0.01);
}

TEST(Tune, FalseAlarmsFallWithTheInterceptAndTheChoiceHasNone) {
    TuneOptions o;
    o.drifts = {2.0};
    o.intercepts = {5.0, 30.0, 1000.0};
    o.delay_runs = 1;
    const TuneResult r = tune(core::default_config(), {synthetic(2, 30, 3)}, o);
    ASSERT_EQ(r.candidates.size(), 3U);
    EXPECT_GE(r.candidates[0].false_alarms, r.candidates[1].false_alarms);
    EXPECT_GE(r.candidates[1].false_alarms, r.candidates[2].false_alarms);
    EXPECT_GT(r.candidates[0].false_alarms, 0);  // a threshold of 5 alarms on these streams
    EXPECT_EQ(r.candidates[2].false_alarms, 0);  // and not one of 1000
    for (const auto& c : r.candidates) {
        if (c.false_alarms > 0) {
            ASSERT_TRUE(c.arl0_s);
            EXPECT_NEAR(*c.arl0_s, r.nominal_s / c.false_alarms, 1e-9);
        } else {
            EXPECT_FALSE(c.arl0_s);
        }
    }
    ASSERT_TRUE(r.chosen);
    EXPECT_EQ(r.candidates[*r.chosen].false_alarms, 0);
    EXPECT_FALSE(r.target_shown);  // 30 s cannot show 3600 s
    // A threshold of 1000 misses 4 sigma_R noise (NIS about 17) that lower ones catch.
    EXPECT_LT(r.candidates[2].detected[0], 1);
}

TEST(Tune, TheFragmentIsAConfigWithTheChosenValues) {
    TuneOptions o;
    o.drifts = {3.0};
    o.intercepts = {40.0};
    o.delay_runs = 1;
    const TuneResult r = tune(core::default_config(), {synthetic(3, 20, 0)}, o);
    ASSERT_TRUE(r.chosen);
    const std::string text = fragment_json(core::default_config(), r);
    const auto parsed = core::parse_config(text);
    ASSERT_TRUE(parsed.config) << parsed.error.pointer << " " << parsed.error.reason << "\n"
                               << text;
    const auto& channels = parsed.config->detect.residual.channels;
    const auto sweep = std::find_if(channels.begin(), channels.end(),
                                    [](const auto& c) { return c.name == "sweep"; });
    ASSERT_NE(sweep, channels.end());
    EXPECT_DOUBLE_EQ(sweep->cusum.drift, 3.0);
    EXPECT_DOUBLE_EQ(sweep->threshold.intercept, 40.0);
    // Everything else is the base's.
    core::Config expected = core::default_config();
    for (auto& c : expected.detect.residual.channels) {
        if (c.name == "sweep") {
            c.cusum.drift = 3.0;
            c.threshold.intercept = 40.0;
            // No false alarm in the flights: their length is the ARL0's lower bound.
            c.arl0_s = r.nominal_s;
        }
    }
    EXPECT_EQ(*parsed.config, expected);
    EXPECT_NE(text.find("\"$comment\""), std::string::npos);
}

}  // namespace
}  // namespace cfguard::evaluate

// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "cfguard/evaluate/closed_loop.hpp"
#include "cfguard/evaluate/suite.hpp"

namespace cfguard::evaluate {

/// A minimal line chart, rendered as a self-contained SVG.
struct Series {
    std::string label;
    std::string color;
    std::vector<std::pair<double, double>> points;
    bool markers = false;  // dots instead of a line
};

struct Chart {
    std::string title;
    std::string x_label;
    std::string y_label;
    bool log_y = false;         // log10 axis; points <= 0 are left out
    bool equal_aspect = false;  // same scale on both axes (paths seen from above)
    std::vector<Series> series;
    std::vector<std::pair<double, std::string>> marks;  // vertical lines at x with a label
};

std::string render_svg(const Chart& chart);

/// The plot of one run the report shows: sweep NIS over time with the onset, detection and
/// override (like thesis Fig. 5.2), the path seen from above, truth against the on-board
/// estimate (Fig. 5.5), or the unbalance estimate per propeller (Fig. 5.20).
std::string plot_run(Plot kind, std::string_view title, const RunResult& run);

}  // namespace cfguard::evaluate

// SPDX-License-Identifier: Apache-2.0
#include "cfguard/evaluate/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace cfguard::evaluate {
namespace {

constexpr double kWidth = 720.0;
constexpr double kHeight = 400.0;
constexpr double kLeft = 70.0;
constexpr double kRight = 150.0;  // room for the legend
constexpr double kTop = 36.0;
constexpr double kBottom = 50.0;
constexpr std::size_t kMaxPoints = 3000;  // per series, so that files stay small

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return buf;
}

std::string label(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

std::string escape(std::string_view s) {
    std::string out;
    for (const char c : s) {
        switch (c) {
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '&':
                out += "&amp;";
                break;
            case '"':
                out += "&quot;";
                break;
            default:
                out += c;
        }
    }
    return out;
}

/// About five round tick values covering [lo, hi].
std::vector<double> ticks(double lo, double hi) {
    const double span = hi - lo;
    const double raw = span / 5.0;
    const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
    double step = magnitude;
    for (const double m : {1.0, 2.0, 5.0, 10.0}) {
        step = m * magnitude;
        if (step >= raw) {
            break;
        }
    }
    std::vector<double> t;
    for (double v = std::ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) {
        t.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
    }
    return t;
}

/// Keeps at most kMaxPoints, taking every n-th.
std::vector<std::pair<double, double>> thin(const std::vector<std::pair<double, double>>& p) {
    if (p.size() <= kMaxPoints) {
        return p;
    }
    std::vector<std::pair<double, double>> out;
    const double every = static_cast<double>(p.size()) / static_cast<double>(kMaxPoints);
    for (std::size_t i = 0; i < kMaxPoints; ++i) {
        out.push_back(p[static_cast<std::size_t>(static_cast<double>(i) * every)]);
    }
    out.push_back(p.back());
    return out;
}

}  // namespace

std::string render_svg(const Chart& chart) {
    double x0 = std::numeric_limits<double>::infinity();
    double x1 = -x0;
    double y0 = x0;
    double y1 = -x0;
    const auto y_of = [&](double y) { return chart.log_y ? std::log10(y) : y; };
    for (const Series& s : chart.series) {
        for (const auto& [x, y] : s.points) {
            if (chart.log_y && !(y > 0.0)) {
                continue;
            }
            x0 = std::min(x0, x);
            x1 = std::max(x1, x);
            y0 = std::min(y0, y_of(y));
            y1 = std::max(y1, y_of(y));
        }
    }
    if (!std::isfinite(x0)) {
        x0 = 0.0;
        x1 = 1.0;
        y0 = 0.0;
        y1 = 1.0;
    }
    const auto widen = [](double& lo, double& hi) {
        if (hi - lo < 1e-9) {
            lo -= 0.5;
            hi += 0.5;
        }
        const double pad = 0.05 * (hi - lo);
        lo -= pad;
        hi += pad;
    };
    widen(x0, x1);
    widen(y0, y1);
    const double pw = kWidth - kLeft - kRight;
    const double ph = kHeight - kTop - kBottom;
    if (chart.equal_aspect) {
        // Grow the shorter span so that one metre is as long on both axes.
        const double scale = std::max((x1 - x0) / pw, (y1 - y0) / ph);
        const double cx = 0.5 * (x0 + x1);
        const double cy = 0.5 * (y0 + y1);
        x0 = cx - 0.5 * scale * pw;
        x1 = cx + 0.5 * scale * pw;
        y0 = cy - 0.5 * scale * ph;
        y1 = cy + 0.5 * scale * ph;
    }
    const auto px = [&](double x) { return kLeft + (x - x0) / (x1 - x0) * pw; };
    const auto py = [&](double y) { return kTop + ph - (y - y0) / (y1 - y0) * ph; };

    std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(kWidth) +
                      "\" height=\"" + num(kHeight) +
                      "\" font-family=\"sans-serif\" font-size=\"12\">\n";
    svg += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    svg += "<text x=\"" + num(kLeft) + "\" y=\"22\" font-size=\"14\">" + escape(chart.title) +
           "</text>\n";
    svg += "<rect x=\"" + num(kLeft) + "\" y=\"" + num(kTop) + "\" width=\"" + num(pw) +
           "\" height=\"" + num(ph) + "\" fill=\"none\" stroke=\"#444\"/>\n";
    for (const double t : ticks(x0, x1)) {
        svg += "<line x1=\"" + num(px(t)) + "\" y1=\"" + num(kTop) + "\" x2=\"" + num(px(t)) +
               "\" y2=\"" + num(kTop + ph) + "\" stroke=\"#eee\"/>\n";
        svg += "<text x=\"" + num(px(t)) + "\" y=\"" + num(kTop + ph + 16) +
               "\" text-anchor=\"middle\">" + label(t) + "</text>\n";
    }
    for (const double t : ticks(y0, y1)) {
        svg += "<line x1=\"" + num(kLeft) + "\" y1=\"" + num(py(t)) + "\" x2=\"" + num(kLeft + pw) +
               "\" y2=\"" + num(py(t)) + "\" stroke=\"#eee\"/>\n";
        svg += "<text x=\"" + num(kLeft - 6) + "\" y=\"" + num(py(t) + 4) +
               "\" text-anchor=\"end\">" + label(chart.log_y ? std::pow(10.0, t) : t) + "</text>\n";
    }
    svg += "<text x=\"" + num(kLeft + pw / 2) + "\" y=\"" + num(kHeight - 12) +
           "\" text-anchor=\"middle\">" + escape(chart.x_label) + "</text>\n";
    svg += "<text transform=\"translate(16," + num(kTop + ph / 2) +
           ") rotate(-90)\" text-anchor=\"middle\">" + escape(chart.y_label) + "</text>\n";
    for (const auto& [x, text] : chart.marks) {
        if (x < x0 || x > x1) {
            continue;
        }
        svg += "<line x1=\"" + num(px(x)) + "\" y1=\"" + num(kTop) + "\" x2=\"" + num(px(x)) +
               "\" y2=\"" + num(kTop + ph) + "\" stroke=\"#c00\" stroke-dasharray=\"4 3\"/>\n";
        svg += "<text x=\"" + num(px(x) + 3) + "\" y=\"" + num(kTop + 12) + "\" fill=\"#c00\">" +
               escape(text) + "</text>\n";
    }
    double legend_y = kTop + 10;
    for (const Series& s : chart.series) {
        std::string path;
        for (const auto& [x, y] : thin(s.points)) {
            if (chart.log_y && !(y > 0.0)) {
                continue;
            }
            if (s.markers) {
                svg += "<circle cx=\"" + num(px(x)) + "\" cy=\"" + num(py(y_of(y))) +
                       "\" r=\"1.5\" fill=\"" + s.color + "\"/>\n";
            } else {
                if (!path.empty()) {
                    path += ' ';
                }
                path += num(px(x));
                path += ',';
                path += num(py(y_of(y)));
            }
        }
        if (!path.empty()) {
            svg += "<polyline fill=\"none\" stroke=\"" + s.color +
                   "\" stroke-width=\"1.2\" points=\"" + path + "\"/>\n";
        }
        svg += "<rect x=\"" + num(kWidth - kRight + 12) + "\" y=\"" + num(legend_y - 9) +
               "\" width=\"12\" height=\"10\" fill=\"" + s.color + "\"/>\n";
        svg += "<text x=\"" + num(kWidth - kRight + 30) + "\" y=\"" + num(legend_y) + "\">" +
               escape(s.label) + "</text>\n";
        legend_y += 18;
    }
    svg += "</svg>\n";
    return svg;
}

std::string plot_run(Plot kind, std::string_view title, const RunResult& run) {
    Chart c;
    c.title = std::string(title) + " (seed " + std::to_string(run.seed) + ")";
    const auto mark = [&](const std::optional<double>& t, const char* what) {
        if (t) {
            c.marks.emplace_back(*t, what);
        }
    };
    switch (kind) {
        case Plot::kNis: {
            c.x_label = "vehicle time [s]";
            c.y_label = "sweep NIS";
            c.log_y = true;
            Series s{"sweep NIS", "#1f77b4", {}, true};
            for (const NisPoint& p : run.sweep_nis) {
                s.points.emplace_back(p.t_s, p.nis);
            }
            c.series.push_back(std::move(s));
            mark(run.onset_s, "onset");
            mark(run.detected_s, "detected");
            mark(run.override_s, "override");
            break;
        }
        case Plot::kPath: {
            c.x_label = "x [m]";
            c.y_label = "y [m]";
            c.equal_aspect = true;
            Series truth{"truth", "#222", {}, false};
            Series estimate{"on-board estimate", "#1f77b4", {}, false};
            for (const TracePoint& p : run.trace) {
                truth.points.emplace_back(p.true_pos_m[0], p.true_pos_m[1]);
                estimate.points.emplace_back(p.est_pos_m[0], p.est_pos_m[1]);
            }
            Series events{"override, touchdown", "#c00", {}, true};
            for (const TracePoint& p : run.trace) {
                const bool at_override =
                    run.override_s && std::abs(p.t_s - *run.override_s) <= 0.0051;
                const bool at_touchdown = run.landed_s && std::abs(p.t_s - *run.landed_s) <= 0.0051;
                if (at_override || at_touchdown) {
                    events.points.emplace_back(p.true_pos_m[0], p.true_pos_m[1]);
                }
            }
            c.series.push_back(std::move(truth));
            c.series.push_back(std::move(estimate));
            c.series.push_back(std::move(events));
            break;
        }
        case Plot::kUnbalance: {
            c.x_label = "vehicle time [s]";
            c.y_label = "estimated unbalance [mg mm]";
            constexpr std::array<const char*, 4> kColors{"#1f77b4", "#d62728", "#2ca02c",
                                                         "#9467bd"};
            for (std::size_t i = 0; i < 4; ++i) {
                Series s{"propeller " + std::to_string(i + 1), kColors[i], {}, false};
                for (const TracePoint& p : run.trace) {
                    s.points.emplace_back(p.t_s, p.unbalance_mg_mm[i]);
                }
                c.series.push_back(std::move(s));
            }
            break;
        }
        case Plot::kNone:
            return {};
    }
    return render_svg(c);
}

}  // namespace cfguard::evaluate

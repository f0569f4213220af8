// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <iosfwd>
#include <string>
#include <variant>
#include <vector>

#include "cfguard/core/mocap_alignment.hpp"
#include "command_io.hpp"

namespace cfguard::svc {

struct TruthOptions : CommandOptions {
    std::string geometry_path;
    std::string mocap_path;
    bool residuals = false;  // also a sweep_residual line per sweep on the track
};

/// Reads a motion-capture CSV in the Lighthouse frame: a header naming `timestamp` [s], `x`,
/// `y`, `z` [m] and the quaternion as `q0,q1,q2,q3` (x, y, z, w, the order of the firmware's
/// kalman-core fixtures) or `qx,qy,qz,qw`; then one pose per line. On error the message names
/// the file, the line and the reason. The timestamps' unit (s, ms, us or ns, named in
/// `time_unit`) is the one that makes the median interval between poses 0.2 ms to 0.2 s;
/// poses come back in seconds.
std::variant<std::vector<core::MocapPose>, std::string> parse_mocap_csv(const std::string& text,
                                                                        const std::string& name,
                                                                        std::string& time_unit);

/// Reads a NumPy .npy array of motion capture in the mocap's own frame: float64 or float32,
/// little-endian, shape (N, 4): t, x, y, z [m] per row, NaN where the body was lost (kept, so
/// that the track has a gap there). The timestamps' unit is told as for the CSV. Poses come
/// back with no attitude (identity). Bad input: a message naming the file and the byte offset.
std::variant<std::vector<core::MocapPose>, std::string> parse_mocap_npy(const std::string& bytes,
                                                                        const std::string& name,
                                                                        std::string& time_unit);

/// `cfguard truth`: aligns a motion-capture track with a real flight's sweeps (the clock
/// offset and rate fitted from the data, core::fit_mocap_clock; for a .npy of positions in the
/// mocap's own frame, the frame too, core::fit_mocap_frame) and writes the track in vehicle
/// time as `truth` lines (pos, vel, and rpy where the mocap has attitude). 0 done, 1 input or
/// output unreadable or unwritable, 2 bad geometry, mocap or command line, 3 nothing to align (no
/// sweeps, more than one vehicle, or no map puts a sweep on the track).
int run_truth(const TruthOptions& options, std::ostream& err);

}  // namespace cfguard::svc

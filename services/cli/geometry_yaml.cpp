// SPDX-License-Identifier: Apache-2.0
#include "geometry_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace cfguard::svc {

namespace {

/// A reason to refuse the file, with the key path it concerns.
struct GeometryError {
    std::string path;
    std::string reason;
};

double number(const YAML::Node& n, const std::string& path) {
    if (!n || !n.IsScalar()) {
        throw GeometryError{path, "expected a number"};
    }
    double v = 0.0;
    if (!YAML::convert<double>::decode(n, v) || !std::isfinite(v)) {
        throw GeometryError{path, "expected a finite number, not '" + n.Scalar() + "'"};
    }
    return v;
}

int station_id(const YAML::Node& key, const std::string& path) {
    int id = -1;
    if (!key.IsScalar() || !YAML::convert<int>::decode(key, id) || id < 0 ||
        id >= core::HostEstimator::kMaxStations) {
        throw GeometryError{path, "base station id must be 0 to " +
                                      std::to_string(core::HostEstimator::kMaxStations - 1)};
    }
    return id;
}

core::BaseStation read_geo(const YAML::Node& geo, const std::string& path) {
    if (!geo.IsMap()) {
        throw GeometryError{path, "expected origin and rotation"};
    }
    const YAML::Node origin = geo["origin"];
    if (!origin || !origin.IsSequence() || origin.size() != 3) {
        throw GeometryError{path + "/origin", "expected 3 numbers [m]"};
    }
    const YAML::Node rot = geo["rotation"];
    if (!rot || !rot.IsSequence() || rot.size() != 3) {
        throw GeometryError{path + "/rotation", "expected 3 rows of 3 numbers"};
    }
    core::BaseStation bs{Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero(), {}};
    for (std::size_t i = 0; i < 3; ++i) {
        const auto row_path = path + "/rotation/" + std::to_string(i);
        bs.pos_m[static_cast<Eigen::Index>(i)] =
            number(origin[i], path + "/origin/" + std::to_string(i));
        if (!rot[i].IsSequence() || rot[i].size() != 3) {
            throw GeometryError{row_path, "expected a row of 3 numbers"};
        }
        for (std::size_t k = 0; k < 3; ++k) {
            bs.rot(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) =
                number(rot[i][k], row_path + "/" + std::to_string(k));
        }
    }
    // The file stores float32 values: a rotation is orthonormal to about 1e-6.
    const double off = (bs.rot * bs.rot.transpose() - Eigen::Matrix3d::Identity()).norm();
    if (off > 1e-3 || bs.rot.determinant() < 0.0) {
        throw GeometryError{path + "/rotation",
                            "not a rotation matrix (|R R' - I| = " + std::to_string(off) + ")"};
    }
    return bs;
}

core::SweepCalibration read_sweep(const YAML::Node& s, const std::string& path) {
    if (!s.IsMap()) {
        throw GeometryError{path, "expected phase, tilt, gibmag, gibphase"};
    }
    return {number(s["phase"], path + "/phase"), number(s["tilt"], path + "/tilt"),
            number(s["gibmag"], path + "/gibmag"), number(s["gibphase"], path + "/gibphase")};
}

core::HostEstimator::Stations read_system(const YAML::Node& root) {
    if (!root.IsMap()) {
        throw GeometryError{"", "expected a Lighthouse system configuration (a map)"};
    }
    if (const YAML::Node type = root["systemType"]; type) {
        if (number(type, "systemType") != 2.0) {
            throw GeometryError{"systemType", "only Lighthouse V2 (systemType 2) is modelled"};
        }
    }
    const YAML::Node geos = root["geos"];
    if (!geos || !geos.IsMap() || geos.size() == 0) {
        throw GeometryError{"geos", "expected the base stations' geometry by id"};
    }
    core::HostEstimator::Stations stations;
    for (const auto& kv : geos) {
        const std::string path = "geos/" + kv.first.Scalar();
        const int id = station_id(kv.first, path);
        stations[static_cast<std::size_t>(id)] = read_geo(kv.second, path);
    }
    if (const YAML::Node calibs = root["calibs"]; calibs) {
        if (!calibs.IsMap()) {
            throw GeometryError{"calibs", "expected the calibration by base station id"};
        }
        for (const auto& kv : calibs) {
            const std::string path = "calibs/" + kv.first.Scalar();
            const int id = station_id(kv.first, path);
            auto& bs = stations[static_cast<std::size_t>(id)];
            if (!bs) {
                throw GeometryError{path, "calibration of a station that has no geometry"};
            }
            const YAML::Node sweeps = kv.second["sweeps"];
            if (!sweeps || !sweeps.IsSequence() || sweeps.size() != 2) {
                throw GeometryError{path + "/sweeps", "expected 2 sweeps"};
            }
            for (std::size_t k = 0; k < 2; ++k) {
                bs->calib[k] = read_sweep(sweeps[k], path + "/sweeps/" + std::to_string(k));
            }
        }
    }
    return stations;
}

}  // namespace

std::variant<core::HostEstimator::Stations, std::string> parse_geometry(const std::string& text,
                                                                        const std::string& name) {
    try {
        return read_system(YAML::Load(text));
    } catch (const GeometryError& e) {
        return "geometry error: " + name + ": " + (e.path.empty() ? "" : e.path + ": ") + e.reason;
    } catch (const YAML::Exception& e) {
        return "geometry error: " + name + ": " + e.what();
    }
}

std::variant<core::HostEstimator::Stations, std::string> load_geometry(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) {
        return "geometry error: " + path + ": cannot read: " + std::strerror(errno);
    }
    std::ostringstream text;
    text << f.rdbuf();
    return parse_geometry(text.str(), path);
}

}  // namespace cfguard::svc

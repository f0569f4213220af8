// SPDX-License-Identifier: Apache-2.0
// Writes a synthetic IMU flight (tests/support/synthetic_flight.hpp) as `cfguard unbalance`
// input: make_imu_flight [DAMAGED(0-4) [TIP_MG [SECONDS [SEED]]]].
#include <cstdio>
#include <cstdlib>

#include "synthetic_flight.hpp"

int main(int argc, char** argv) {
    const int damaged = argc > 1 ? std::atoi(argv[1]) : 0;
    const double tip_mg = argc > 2 ? std::atof(argv[2]) : 17.0;
    cfguard::testing::SyntheticFlight fl;
    fl.seconds = argc > 3 ? std::atof(argv[3]) : 30.0;
    fl.seed = argc > 4 ? static_cast<unsigned>(std::atoi(argv[4])) : 1u;
    if (damaged < 0 || damaged > 4 || tip_mg < 0.0 || fl.seconds <= 0.0) {
        std::fprintf(stderr, "usage: make_imu_flight [DAMAGED(0-4) [TIP_MG [SECONDS [SEED]]]]\n");
        return 2;
    }
    if (damaged > 0) {
        fl.mr_mg_mm[damaged - 1] = tip_mg * 22.0;  // the tip of a 22 mm propeller
    }
    cfguard::testing::generate_flight(fl, [](const cfguard::testing::ImuSample& s) {
        std::printf(R"({"t_us":%lld,"vehicle":"cf1","type":"imu","acc":[%.6f,%.6f,%.6f],)"
                    R"("gyro":[0,0,0],"pwm":[%.1f,%.1f,%.1f,%.1f]})"
                    "\n",
                    static_cast<long long>(s.t_us), s.acc_mps2[0], s.acc_mps2[1], s.acc_mps2[2],
                    s.pwm[0], s.pwm[1], s.pwm[2], s.pwm[3]);
    });
    return 0;
}

// SPDX-License-Identifier: Apache-2.0
#include "cfguard/core/cusum.hpp"

namespace cfguard::core {

CusumStep Cusum::update(double s, double threshold) {
    const double g = g_ + s - drift_;
    g_ = g > 0.0 ? g : 0.0;
    if (threshold > 0.0 && g_ > threshold) {
        const double fired = g_;
        g_ = 0.0;
        return {fired, true};
    }
    return {g_, false};
}

}  // namespace cfguard::core

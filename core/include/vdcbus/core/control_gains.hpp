// Gains of the VDC law; the robot file's optional `control:` section sets them.
#pragma once

namespace vdc {

struct ControlGains {
    double lambda = 20.0;              // λ_k of seed eq. 6, 1/s (master side)
    double link_gain_linear = 50.0;    // K_B, K_T diagonal, linear part, N·s/m (seed eqs. 11, 12)
    double link_gain_angular = 2.0;    // K_B, K_T diagonal, angular part, N·m·s/rad
    double joint_gain = 10.0;          // k_k of seed eq. 19, N·m·s/rad
    bool adaptation = false;           // P-function adaptation on/off (seed eqs. 15, 16, 23)
    double link_update_gain = 0.0;     // ρ for the 13 link parameters
    double joint_update_gain = 0.0;    // ρ for the 4 joint parameters
    double bound_fraction = 0.5;       // θ± = θ̂(0) ± fraction·max(|θ̂(0)|, floor), see p_function.hpp bounds_around
};

}  // namespace vdc

#include "vdcbus/core/rigid_body.hpp"

#include "vdcbus/core/spatial.hpp"

namespace vdc {

Theta13 rigid_body_parameters(const RigidBody& b) {
    const double m = b.mass;
    const Vec3& r = b.com;
    const Mat3& I = b.inertia;
    Theta13 t;
    t << m, m * r.x(), m * r.y(), m * r.z(), m * r.x() * r.x(), m * r.y() * r.y(),
        m * r.z() * r.z(), m * r.x() * r.y() - I(0, 1), m * r.x() * r.z() - I(0, 2),
        m * r.y() * r.z() - I(1, 2), I(0, 0), I(1, 1), I(2, 2);
    return t;
}

Mat6 mass_matrix(const RigidBody& b) {
    const Mat3 rx = skew(b.com);
    Mat6 M;
    M.topLeftCorner<3, 3>() = b.mass * Mat3::Identity();
    M.topRightCorner<3, 3>() = -b.mass * rx;
    M.bottomLeftCorner<3, 3>() = b.mass * rx;
    M.bottomRightCorner<3, 3>() = b.inertia - b.mass * rx * rx;
    return M;
}

Mat6 coriolis_matrix(const RigidBody& b, const Vec3& omega) {
    const Mat3 rx = skew(b.com), wx = skew(omega);
    Mat6 C;
    C.topLeftCorner<3, 3>() = b.mass * wx;
    C.topRightCorner<3, 3>() = -b.mass * wx * rx;
    C.bottomLeftCorner<3, 3>() = b.mass * rx * wx;
    C.bottomRightCorner<3, 3>() = wx * b.inertia + b.inertia * wx - b.mass * rx * wx * rx;
    return C;
}

Vec6 gravity_force(const RigidBody& b, const Vec3& g_up) {
    Vec6 G;
    G.head<3>() = b.mass * g_up;
    G.tail<3>() = b.mass * b.com.cross(g_up);
    return G;
}

namespace {
// S u = L(u) [S_xx, S_yy, S_zz, S_xy, S_xz, S_yz]ᵀ for a symmetric S.
Eigen::Matrix<double, 3, 6> symmetric_product_operator(const Vec3& u) {
    Eigen::Matrix<double, 3, 6> L;
    L << u.x(), 0.0, 0.0, u.y(), u.z(), 0.0,
         0.0, u.y(), 0.0, u.x(), 0.0, u.z(),
         0.0, 0.0, u.z(), 0.0, u.x(), u.y();
    return L;
}
}  // namespace

// Closed form. With h = m r, I_O = I_c − m[r×][r×] (inertia about A's origin) and
// s = m|r|², the identity [ω×][r×][r×] + [r×][r×][ω×] − [r×][ω×][r×] = −|r|²[ω×] turns
// M_A V̇ + C_A V + G_A into
//   f = m a − h × ω̇_r − ω × (h × ω_r),              a = v̇_r + ω × v_r + g_up
//   n = h × a + I_O (ω̇_r + ω × ω_r) + ω × (I_O ω_r) − s ω × ω_r,
// linear in (m, h, I_O, s), and those are linear in θ_A:
//   I_O = [[θ11+θ6+θ7, −θ8, −θ9], [−θ8, θ12+θ5+θ7, −θ10], [−θ9, −θ10, θ13+θ5+θ6]],
//   s = θ5 + θ6 + θ7.
Regressor13 rigid_body_regressor(const Vec6& dVr, const Vec3& omega, const Vec6& Vr,
                                 const Vec3& g_up) {
    const Vec3 vr = Vr.head<3>(), wr = Vr.tail<3>();
    const Vec3 dvr = dVr.head<3>(), dwr = dVr.tail<3>();
    const Mat3 wx = skew(omega);
    const Vec3 a = dvr + omega.cross(vr) + g_up;

    // Columns of I_O's contribution, one per entry (xx, yy, zz, xy, xz, yz).
    const Eigen::Matrix<double, 3, 6> N =
        symmetric_product_operator(dwr + omega.cross(wr)) + wx * symmetric_product_operator(wr);
    const Vec3 cs = -omega.cross(wr);  // the s = m|r|² column

    Regressor13 Y = Regressor13::Zero();
    Y.block<3, 1>(0, 0) = a;
    // f(h) = ([ω̇_r×] + [ω×][ω_r×]) h;  n(h) = −[a×] h
    Y.block<3, 3>(0, 1) = skew(dwr) + wx * skew(wr);
    Y.block<3, 3>(3, 1) = -skew(a);
    Y.block<3, 1>(3, 4) = N.col(1) + N.col(2) + cs;   // m r_x²
    Y.block<3, 1>(3, 5) = N.col(0) + N.col(2) + cs;   // m r_y²
    Y.block<3, 1>(3, 6) = N.col(0) + N.col(1) + cs;   // m r_z²
    Y.block<3, 1>(3, 7) = -N.col(3);                  // m r_x r_y − I_xy
    Y.block<3, 1>(3, 8) = -N.col(4);                  // m r_x r_z − I_xz
    Y.block<3, 1>(3, 9) = -N.col(5);                  // m r_y r_z − I_yz
    Y.block<3, 1>(3, 10) = N.col(0);                  // I_xx
    Y.block<3, 1>(3, 11) = N.col(1);                  // I_yy
    Y.block<3, 1>(3, 12) = N.col(2);                  // I_zz
    return Y;
}

}  // namespace vdc

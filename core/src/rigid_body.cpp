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

// Closed form. With h = m r, I_O = I_c − m[r×][r×] (inertia about A's origin) and
// s = m|r|², the identity [ω×][r×][r×] + [r×][r×][ω×] − [r×][ω×][r×] = −|r|²[ω×] turns
// M_A V̇ + C_A V + G_A into
//   f = m a − h × ω̇_r − ω × (h × ω_r),              a = v̇_r + ω × v_r + g_up
//   n = h × a + I_O (ω̇_r + ω × ω_r) + ω × (I_O ω_r) − s ω × ω_r,
// linear in (m, h, I_O, s), and those are linear in θ_A:
//   I_O = [[θ11+θ6+θ7, −θ8, −θ9], [−θ8, θ12+θ5+θ7, −θ10], [−θ9, −θ10, θ13+θ5+θ6]],
//   s = θ5 + θ6 + θ7.
// Written out coefficient by coefficient (it runs twice per module and cycle): I_O's part is
// N = L(ω̇_r + ω × ω_r) + [ω×] L(ω_r), where S u = L(u) [S_xx, S_yy, S_zz, S_xy, S_xz, S_yz]ᵀ
// for a symmetric S; column j of [ω×] L(ω_r) is ω × (column j of L(ω_r)).
Regressor13 rigid_body_regressor(const Vec6& dVr, const Vec3& omega, const Vec6& Vr,
                                 const Vec3& g_up) {
    const double wx = omega.x(), wy = omega.y(), wz = omega.z();
    const double rx = Vr(3), ry = Vr(4), rz = Vr(5);  // ω_r
    // a = v̇_r + ω × v_r + g_up
    const double ax = dVr(0) + (wy * Vr(2) - wz * Vr(1)) + g_up.x();
    const double ay = dVr(1) + (wz * Vr(0) - wx * Vr(2)) + g_up.y();
    const double az = dVr(2) + (wx * Vr(1) - wy * Vr(0)) + g_up.z();
    // c = ω × ω_r; u = ω̇_r + c
    const double cx = wy * rz - wz * ry, cy = wz * rx - wx * rz, cz = wx * ry - wy * rx;
    const double ux = dVr(3) + cx, uy = dVr(4) + cy, uz = dVr(5) + cz;
    const double dx = dVr(3), dy = dVr(4), dz = dVr(5);  // ω̇_r

    // N's columns (xx, yy, zz, xy, xz, yz).
    const double n0[3] = {ux, rx * wz, -rx * wy};                                // L e_x ux + ω × (rx, 0, 0)
    const double n1[3] = {-ry * wz, uy, ry * wx};                                // ω × (0, ry, 0)
    const double n2[3] = {rz * wy, -rz * wx, uz};                                // ω × (0, 0, rz)
    const double n3[3] = {uy - wz * rx, ux + wz * ry, wx * rx - wy * ry};        // (uy, ux, 0) + ω × (ry, rx, 0)
    const double n4[3] = {uz + wy * rx, -(wx * rx - wz * rz), ux - wy * rz};     // (uz, 0, ux) + ω × (rz, 0, rx)
    const double n5[3] = {wy * ry - wz * rz, uz - wx * ry, uy + wx * rz};        // (0, uz, uy) + ω × (0, rz, ry)

    Regressor13 Y;
    // Force rows: f = m a + ([ω̇_r×] + [ω×][ω_r×]) h, with [ω×][ω_r×] = ω_r ωᵀ − (ω·ω_r) I.
    const double wr = wx * rx + wy * ry + wz * rz;
    Y(0, 0) = ax;
    Y(1, 0) = ay;
    Y(2, 0) = az;
    Y(0, 1) = rx * wx - wr;
    Y(0, 2) = -dz + rx * wy;
    Y(0, 3) = dy + rx * wz;
    Y(1, 1) = dz + ry * wx;
    Y(1, 2) = ry * wy - wr;
    Y(1, 3) = -dx + ry * wz;
    Y(2, 1) = -dy + rz * wx;
    Y(2, 2) = dx + rz * wy;
    Y(2, 3) = rz * wz - wr;
    for (int j = 4; j < 13; ++j) Y(0, j) = Y(1, j) = Y(2, j) = 0.0;
    // Moment rows: n(h) = −[a×] h, then I_O's and s's columns.
    Y(3, 0) = Y(4, 0) = Y(5, 0) = 0.0;
    Y(3, 1) = 0.0;
    Y(3, 2) = az;
    Y(3, 3) = -ay;
    Y(4, 1) = -az;
    Y(4, 2) = 0.0;
    Y(4, 3) = ax;
    Y(5, 1) = ay;
    Y(5, 2) = -ax;
    Y(5, 3) = 0.0;
    const double cs[3] = {-cx, -cy, -cz};  // the s = m|r|² column, −ω × ω_r
    for (int i = 0; i < 3; ++i) {
        Y(3 + i, 4) = n1[i] + n2[i] + cs[i];  // m r_x²
        Y(3 + i, 5) = n0[i] + n2[i] + cs[i];  // m r_y²
        Y(3 + i, 6) = n0[i] + n1[i] + cs[i];  // m r_z²
        Y(3 + i, 7) = -n3[i];                 // m r_x r_y − I_xy
        Y(3 + i, 8) = -n4[i];                 // m r_x r_z − I_xz
        Y(3 + i, 9) = -n5[i];                 // m r_y r_z − I_yz
        Y(3 + i, 10) = n0[i];                 // I_xx
        Y(3 + i, 11) = n1[i];                 // I_yy
        Y(3 + i, 12) = n2[i];                 // I_zz
    }
    return Y;
}

// Y's structural zeros: rows 0-2 of columns 4-12 and rows 3-5 of column 0.
Vec6 regressor_times(const Regressor13& y, const Theta13& theta) {
    Vec6 f;
    for (int i = 0; i < 3; ++i)
        f(i) = y(i, 0) * theta(0) + y(i, 1) * theta(1) + y(i, 2) * theta(2) + y(i, 3) * theta(3);
    // The three moment rows side by side (independent sums, each in column order).
    double n0 = y(3, 1) * theta(1), n1 = y(4, 1) * theta(1), n2 = y(5, 1) * theta(1);
    for (int j = 2; j < 13; ++j) {
        n0 += y(3, j) * theta(j);
        n1 += y(4, j) * theta(j);
        n2 += y(5, j) * theta(j);
    }
    f(3) = n0;
    f(4) = n1;
    f(5) = n2;
    return f;
}

Theta13 regressor_transpose_times(const Regressor13& y, const Vec6& e) {
    Theta13 s;
    s(0) = y(0, 0) * e(0) + y(1, 0) * e(1) + y(2, 0) * e(2);
    for (int j = 1; j < 4; ++j)
        s(j) = y(0, j) * e(0) + y(1, j) * e(1) + y(2, j) * e(2) + y(3, j) * e(3) + y(4, j) * e(4) + y(5, j) * e(5);
    for (int j = 4; j < 13; ++j) s(j) = y(3, j) * e(3) + y(4, j) * e(4) + y(5, j) * e(5);
    return s;
}

}  // namespace vdc

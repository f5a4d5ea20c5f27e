# demo6 with P-function adaptation on (seed eqs. 15, 16, 23): the same arm as demo6.yaml;
# update gains as measured in docs/results.md with vdc-hil --perturb 0.3.
# demo6: a 6-module spatial arm built from identical modules like the seed paper's
# (2.6 kg each: 1.1 kg proximal housing + 1.5 kg distal housing; brushless motor with a 1:100
# harmonic drive, 11 N·m peak). Schema and units: docs/robot-file.md.
#
# Frames of module k (seed Section III): B_k on its base interface, A_k on the joint axis
# (z = joint axis), T_k on its tip interface. T_k is bolted to B_(k+1).
# Every module here has its joint axis along B_k's z, 6 cm up; its tip is 9 cm further up
# and turned ±90° about x, so the joint axes alternate vertical / horizontal and the arm at
# q = 0 is a staircase in the base's y-z plane (up, along -y, up, along -y, ...).
#
# Gravity at q = 0: the vertical joints carry no gravity torque, the horizontal ones only the
# small x offsets of the centres of mass. Worst static case (KDL RNE, tests/robot):
#   q = 0: max |τ| = 0.42 N·m (m2, 4% of 11 N·m). Sampled |q_i| ≤ 0.1 rad: ≤ 36%;
#   |q_i| ≤ 0.3 rad: ≤ 93% of the limit (2000 random states each).
#
# To write your own: copy one module entry, measure or CAD-export the two links (mass, centre
# of mass, inertia about the centre of mass as URDF's <inertia>), and give the drive's
# reflected rotor inertia and friction. Lengths m, angles rad, masses kg.
name: demo6-adaptive
gravity: [0.0, 0.0, -9.81]              # gravitational acceleration in the base frame, m/s²
base_mount: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}   # pose of B_1 in the base frame
modules:
  - name: m1
    joint_frame: {xyz: [0.0, 0.0, 0.06], rpy: [0.0, 0.0, 0.0]}   # A_k 6 cm above the interface; joint axis = B_k's z
    tip_frame: {xyz: [0.0, 0.0, 0.09], rpy: [1.5707963267948966, 0.0, 0.0]}   # tip faces A_k's -y: next axis turns +90 deg about x
    proximal_link:   # motor housing, fixed to B_k; com and inertia in B_k
      mass: 1.1
      com: [0.003, 0.002, 0.028]
      inertia: {ixx: 0.00102, iyy: 0.00098, izz: 0.00137, ixy: 0.00001, ixz: -0.00002, iyz: 0.000015}
    distal_link:   # output housing, turns with q_k; com and inertia in T_k
      mass: 1.5
      com: [0.004, -0.044, 0.003]
      inertia: {ixx: 0.00195, iyy: 0.00188, izz: 0.0019, ixy: -3e-05, ixz: -2e-05, iyz: -4e-05}
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02}   # I_m (1:100 reflected), k_c, k_v, c
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
  - name: m2
    joint_frame: {xyz: [0.0, 0.0, 0.06], rpy: [0.0, 0.0, 0.0]}
    tip_frame: {xyz: [0.0, 0.0, 0.09], rpy: [-1.5707963267948966, 0.0, 0.0]}
    proximal_link:
      mass: 1.1
      com: [0.003, 0.002, 0.028]
      inertia: {ixx: 0.00102, iyy: 0.00098, izz: 0.00137, ixy: 0.00001, ixz: -0.00002, iyz: 0.000015}
    distal_link:
      mass: 1.5
      com: [0.004, 0.044, -0.003]
      inertia: {ixx: 0.00195, iyy: 0.00188, izz: 0.0019, ixy: 3e-05, ixz: 2e-05, iyz: -4e-05}
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02}
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
  - name: m3
    joint_frame: {xyz: [0.0, 0.0, 0.06], rpy: [0.0, 0.0, 0.0]}
    tip_frame: {xyz: [0.0, 0.0, 0.09], rpy: [1.5707963267948966, 0.0, 0.0]}
    proximal_link:
      mass: 1.1
      com: [0.003, 0.002, 0.028]
      inertia: {ixx: 0.00102, iyy: 0.00098, izz: 0.00137, ixy: 0.00001, ixz: -0.00002, iyz: 0.000015}
    distal_link:
      mass: 1.5
      com: [0.004, -0.044, 0.003]
      inertia: {ixx: 0.00195, iyy: 0.00188, izz: 0.0019, ixy: -3e-05, ixz: -2e-05, iyz: -4e-05}
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02}
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
  - name: m4
    joint_frame: {xyz: [0.0, 0.0, 0.06], rpy: [0.0, 0.0, 0.0]}
    tip_frame: {xyz: [0.0, 0.0, 0.09], rpy: [-1.5707963267948966, 0.0, 0.0]}
    proximal_link:
      mass: 1.1
      com: [0.003, 0.002, 0.028]
      inertia: {ixx: 0.00102, iyy: 0.00098, izz: 0.00137, ixy: 0.00001, ixz: -0.00002, iyz: 0.000015}
    distal_link:
      mass: 1.5
      com: [0.004, 0.044, -0.003]
      inertia: {ixx: 0.00195, iyy: 0.00188, izz: 0.0019, ixy: 3e-05, ixz: 2e-05, iyz: -4e-05}
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02}
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
  - name: m5
    joint_frame: {xyz: [0.0, 0.0, 0.06], rpy: [0.0, 0.0, 0.0]}
    tip_frame: {xyz: [0.0, 0.0, 0.09], rpy: [1.5707963267948966, 0.0, 0.0]}
    proximal_link:
      mass: 1.1
      com: [0.003, 0.002, 0.028]
      inertia: {ixx: 0.00102, iyy: 0.00098, izz: 0.00137, ixy: 0.00001, ixz: -0.00002, iyz: 0.000015}
    distal_link:
      mass: 1.5
      com: [0.004, -0.044, 0.003]
      inertia: {ixx: 0.00195, iyy: 0.00188, izz: 0.0019, ixy: -3e-05, ixz: -2e-05, iyz: -4e-05}
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02}
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
  - name: m6
    joint_frame: {xyz: [0.0, 0.0, 0.06], rpy: [0.0, 0.0, 0.0]}   # A_k 6 cm above the interface; joint axis = B_k's z
    tip_frame: {xyz: [0.0, 0.0, 0.09], rpy: [0.0, 0.0, 0.0]}   # tool flange, straight on
    proximal_link:   # motor housing, fixed to B_k; com and inertia in B_k
      mass: 1.1
      com: [0.003, 0.002, 0.028]
      inertia: {ixx: 0.00102, iyy: 0.00098, izz: 0.00137, ixy: 0.00001, ixz: -0.00002, iyz: 0.000015}
    distal_link:   # output housing, turns with q_k; com and inertia in T_k
      mass: 1.5
      com: [0.004, -0.003, -0.044]
      inertia: {ixx: 0.00195, iyy: 0.0019, izz: 0.00188, ixy: 2e-05, ixz: -3e-05, iyz: 4e-05}
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02}   # I_m (1:100 reflected), k_c, k_v, c
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
# Optional sections (defaults shown); delete them to use the defaults.
protocol:
  profile: compact16                    # compact16 (seed's 24/16-bit packing) or full32
  ethertype: 0x88B5                     # 0x0600..0xFFFF
control:
  lambda: 20.0                          # λ of seed eq. 6, 1/s
  link_gain_linear: 50.0                # K_B, K_T linear part, N·s/m
  link_gain_angular: 2.0                # K_B, K_T angular part, N·m·s/rad
  joint_gain: 10.0                      # k of seed eq. 19, N·m·s/rad
  adaptation: true
  link_update_gain: 0.5
  joint_update_gain: 5.0
  bound_fraction: 0.6

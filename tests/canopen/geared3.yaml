# geared3: the first three modules of robots/demo6.yaml, each with a different drive scaling
# (encoder counts, gear, offset, direction, rated torque), for the tests that run the arm behind
# simulated CiA 402 drives (vdc-hil --drives cia402): a wrong sign, scale or offset anywhere on
# the way (robot file, Cia402Joint, vdc-drive-sim) shows up as torques or positions that do not
# match. The dynamics are demo6's; the gains (at the end) are for 25-50 Hz.
name: geared3
gravity: [0.0, 0.0, -9.81]
base_mount: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
modules:
  - name: m1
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
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02,
            scaling: {counts_per_revolution: 4096, gear_ratio: 50, position_offset: 0.1, direction: -1, rated_torque: 0.05}}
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
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02,
            scaling: {counts_per_revolution: 131072, gear_ratio: 100, position_offset: 0.0, direction: 1, rated_torque: 0.04}}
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
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02,
            scaling: {counts_per_revolution: 16384, gear_ratio: 120, position_offset: -0.05, direction: -1, rated_torque: 0.03}}
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
# Gains for 25-50 Hz (the rates a three-module run holds in User-Mode Linux; the comparison test
# runs at 25 Hz, docs/hil.md). For the joint's
# velocity loop on the reflected inertia I_m (seed eq. 19) the discrete poles are the roots of
# z - 1 + a with a = G·T/I_m, stable for a < 2, or of z^2 - z + a when the feedback is a period
# old (a SYNC at D: an earlier design of the CiA 402 path), stable for a < 1; G is the joint
# gain plus what the link gains and λ·I_m add through the chain. demo6's gains (k = 10, K_B 50 /
# 2, λ 20) give k·T/I_m = 2.9 alone at 50 Hz; these lower every term of G about fivefold (at 25
# Hz: k·T/I_m = 0.29, λT = 0.2).
control:
  lambda: 5.0
  joint_gain: 0.5
  link_gain_linear: 10.0
  link_gain_angular: 0.2

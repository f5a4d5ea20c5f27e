# demo6-zero-g: demo6 (robots/demo6.yaml) with gravity off, for scale runs of the bus:
# `vdc-hil --modules 64 --base-robot robots/demo6-zero-g.yaml --rate 250` replicates its first
# module 64 times. A chain of 64 demo6 modules cannot carry its own weight (its first joints
# saturate at 11 N·m and it falls until a velocity limit stops it), so the test of 64 modules
# on one bus is run as a space arm. Everything else is demo6's.
name: demo6-zero-g
gravity: [0.0, 0.0, 0.0]                # no gravity (see above)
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
  adaptation: false                     # P-function adaptation (seed eqs. 15, 16, 23)

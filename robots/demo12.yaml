# demo12: twelve of the demo6 modules (2.6 kg, 11 N·m peak, 1:100 harmonic drive), the 12-module
# arm of the seed paper's timing test. Schema and units: docs/robot-file.md; demo6.yaml explains
# the module entries.
#
# Twelve 2.6 kg modules cannot hold a 1.8 m arm against gravity on 11 N·m joints, so this
# layout keeps every centre of mass close to the horizontal joint axes: the tips turn
# +90°, +90°, -90°, -90°, ... about x, so at q = 0 the arm is a meander in the y-z plane
# (up 15 cm, along -y, down 15 cm, along -y, ...) on a 0.5 m pedestal. The vertical joints carry
# no gravity torque at q = 0, the horizontal joints (axes along -y) only the x offsets of the
# centres of mass. Worst static case (KDL RNE, tests/robot):
#   q = 0: max |τ| = 0.97 N·m (m2, 9% of 11 N·m). Sampled |q_i| ≤ 0.05 rad: ≤ 88%;
#   |q_i| ≤ 0.1 rad: up to 162% of the limit. So move demo12 by a few hundredths of a
#   radian per joint when gravity is on.
name: demo12
gravity: [0.0, 0.0, -9.81]
base_mount: {xyz: [0.0, 0.0, 0.5], rpy: [0.0, 0.0, 0.0]}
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
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02}
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
  - name: m2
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
  - name: m3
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
  - name: m7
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
  - name: m8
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
  - name: m9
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
  - name: m10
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
  - name: m11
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
  - name: m12
    joint_frame: {xyz: [0.0, 0.0, 0.06], rpy: [0.0, 0.0, 0.0]}
    tip_frame: {xyz: [0.0, 0.0, 0.09], rpy: [0.0, 0.0, 0.0]}
    proximal_link:
      mass: 1.1
      com: [0.003, 0.002, 0.028]
      inertia: {ixx: 0.00102, iyy: 0.00098, izz: 0.00137, ixy: 0.00001, ixz: -0.00002, iyz: 0.000015}
    distal_link:
      mass: 1.5
      com: [0.004, -0.003, -0.044]
      inertia: {ixx: 0.00195, iyy: 0.0019, izz: 0.00188, ixy: 2e-05, ixz: -3e-05, iyz: 4e-05}
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02}
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}

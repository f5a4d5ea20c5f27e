# replay1: the first module of robots/demo6.yaml alone, so that the vdc-replay test runs one
# master and one module daemon (tests/replay/replay_veth_test.cpp).
name: replay1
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
    drive: {rotor_inertia: 0.07, coulomb: 0.4, viscous: 0.8, offset: 0.02}
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
protocol:
  profile: compact16
  ethertype: 0x88B5

# SMPL-X mean-shape humanoid: the one table the builder reads (bodies, geoms, gains, limits).
# Per body: origin in the parent frame [m]; one geom (capsule from-to or box half-sizes at a centre,
# body frame [m]); density [kg/m^3]; PD gains kp [N*m/rad] / kd [N*m*s/rad]; hinge ranges per axis x, y, z [deg].
# ref_mass [kg] is the reference value, used only to check the density-derived mass.
name: smplx_mean_shape
description: SMPL-X mean-shape humanoid (52 bodies, free root + 51 x 3 hinge DoF). Numbers from shared/reference/smplx_humanoid_table.md. z-up,
  metres, kg/m^3, N*m/rad.
root_height: 0.95
armature: 0.02
friction: 1.0
# Torque limit of every hinge's PD actuator [N*m]: the motor strength of the public SMPL humanoid MJCF that the
# reference controllers build on (motors of gear 500, control range +-1). With it the humanoid survives random PD
# targets at the paper's 120 Hz; unlimited torques throw it into spins that need 240 Hz (benchmarks/RESULTS.md).
# null: unlimited.
effort_limit: 500.0
# Body pairs of the reference table that must not collide (parent-child pairs aside).
self_collision_exclude:
- [Torso, Chest]
- [Head, Chest]
- [L_Knee, R_Ankle]
- [L_Knee, R_Toe]
- [R_Knee, L_Ankle]
- [R_Knee, L_Toe]
- [L_Knee, L_Toe]
- [R_Knee, R_Toe]
- [L_Shoulder, Chest]
- [R_Shoulder, Chest]
self_collision_groups:
# Bodies of one group never collide with each other (besides each body with its parent, which MuJoCo
# filters itself). The groups cover every pair above; SolverMuJoCo compiles them into contype/conaffinity
# masks, which it cannot do for arbitrary pairs once worlds hold different object meshes.
- [Chest, Torso, Head, L_Shoulder, R_Shoulder]
- [L_Knee, R_Knee, L_Ankle, R_Ankle, L_Toe, R_Toe]
bodies:
- name: Pelvis
  parent: null
  pos: [0.0031, -0.3514, 0.012]
  geom:
    type: box
    half: [0.084, 0.1079, 0.0846]
    at: [-0.0168, -0.0031, -0.0215]
  density: 3022.0
  ref_mass: 18.537
- name: L_Hip
  parent: Pelvis
  pos: [-0.026, 0.0582, -0.0928]
  geom:
    type: capsule
    radius: 0.0605
    fromto: [-0.0019, 0.0109, -0.0758, -0.0075, 0.0438, -0.303]
  density: 2040.8
  ref_mass: 7.282
  kp: 800.0
  kd: 80.0
  range_deg: [&id001 [-180.0, 180.0], *id001, *id001]
- name: L_Knee
  parent: L_Hip
  pos: [-0.0094, 0.0547, -0.3788]
  geom:
    type: capsule
    radius: 0.0533
    fromto: [-0.0064, -0.0087, -0.0806, -0.0255, -0.0348, -0.3224]
  density: 1234.6
  ref_mass: 3.471
  kp: 800.0
  kd: 80.0
  range_deg: [&id002 [-180.0, 180.0], *id002, *id002]
- name: L_Ankle
  parent: L_Knee
  pos: [-0.0319, -0.0435, -0.4031]
  geom:
    type: box
    half: [0.0857, 0.0498, 0.0463]
    at: [0.0232, 0.0407, -0.0287]
  density: 445.8
  ref_mass: 0.705
  kp: 800.0
  kd: 80.0
  range_deg: [&id003 [-180.0, 180.0], *id003, *id003]
- name: L_Toe
  parent: L_Ankle
  pos: [0.1182, 0.0473, -0.058]
  geom:
    type: box
    half: [0.0495, 0.0478, 0.0205]
    at: [0.0256, -0.0065, 0.0034]
  density: 421.8
  ref_mass: 0.164
  kp: 500.0
  kd: 50.0
  range_deg: [&id004 [-180.0, 180.0], *id004, *id004]
- name: R_Hip
  parent: Pelvis
  pos: [-0.0213, -0.0633, -0.1039]
  geom:
    type: capsule
    radius: 0.0598
    fromto: [-0.0034, -0.0088, -0.0725, -0.0135, -0.0354, -0.2899]
  density: 2040.8
  ref_mass: 6.855
  kp: 800.0
  kd: 80.0
  range_deg: [&id005 [-180.0, 180.0], *id005, *id005]
- name: R_Knee
  parent: R_Hip
  pos: [-0.0168, -0.0442, -0.3624]
  geom:
    type: capsule
    radius: 0.0551
    fromto: [-0.004, 0.0031, -0.0821, -0.0162, 0.0123, -0.3286]
  density: 1234.6
  ref_mass: 3.773
  kp: 800.0
  kd: 80.0
  range_deg: [&id006 [-180.0, 180.0], *id006, *id006]
- name: R_Ankle
  parent: R_Knee
  pos: [-0.0202, 0.0154, -0.4107]
  geom:
    type: box
    half: [0.0857, 0.0498, 0.0464]
    at: [0.0142, -0.0243, -0.0263]
  density: 445.8
  ref_mass: 0.706
  kp: 800.0
  kd: 80.0
  range_deg: [&id007 [-180.0, 180.0], *id007, *id007]
- name: R_Toe
  parent: R_Ankle
  pos: [0.119, -0.0388, -0.0583]
  geom:
    type: box
    half: [0.0495, 0.0478, 0.0205]
    at: [0.0158, 0.0145, 0.0062]
  density: 421.8
  ref_mass: 0.164
  kp: 500.0
  kd: 50.0
  range_deg: [&id008 [-180.0, 180.0], *id008, *id008]
- name: Torso
  parent: Pelvis
  pos: [-0.0276, -0.0028, 0.1099]
  geom:
    type: capsule
    radius: 0.0719
    fromto: [-0.0027, 0.0043, 0.0593, -0.0033, 0.0052, 0.0725]
  density: 2040.8
  ref_mass: 3.616
  kp: 1000.0
  kd: 100.0
  range_deg: [&id009 [-180.0, 180.0], *id009, *id009]
- name: Spine
  parent: Torso
  pos: [-0.0059, 0.0094, 0.1319]
  geom:
    type: capsule
    radius: 0.076
    fromto: [0.0128, -0.0051, 0.0235, 0.0156, -0.0062, 0.0287]
  density: 2040.8
  ref_mass: 3.975
  kp: 1000.0
  kd: 100.0
  range_deg: [&id010 [-180.0, 180.0], *id010, *id010]
- name: Chest
  parent: Spine
  pos: [0.0284, -0.0113, 0.0522]
  geom:
    type: capsule
    radius: 0.1028
    fromto: [-0.0078, -0.002, 0.0502, -0.0096, -0.0025, 0.0613]
  density: 2040.8
  ref_mass: 10.05
  kp: 1000.0
  kd: 100.0
  range_deg: [&id011 [-180.0, 180.0], *id011, *id011]
- name: Neck
  parent: Chest
  pos: [-0.0316, -0.0122, 0.1652]
  geom:
    type: capsule
    radius: 0.0419
    fromto: [0.0041, 0.005, 0.0321, 0.0166, 0.0198, 0.1284]
  density: 1000.0
  ref_mass: 0.85
  kp: 500.0
  kd: 50.0
  range_deg: [&id012 [-180.0, 180.0], *id012, *id012]
- name: Head
  parent: Neck
  pos: [0.0207, 0.0248, 0.1605]
  geom:
    type: box
    half: [0.0797, 0.0609, 0.1096]
    at: [-0.0008, -0.0111, 0.0414]
  density: 1018.5
  ref_mass: 4.335
  kp: 500.0
  kd: 50.0
  range_deg: [&id013 [-180.0, 180.0], *id013, *id013]
- name: L_Thorax
  parent: Chest
  pos: [-0.0072, 0.0464, 0.0849]
  geom:
    type: capsule
    radius: 0.0488
    fromto: [-0.0031, 0.0238, 0.0115, -0.0124, 0.0954, 0.0462]
  density: 1000.0
  ref_mass: 1.086
  kp: 500.0
  kd: 50.0
  range_deg: [&id014 [-180.0, 180.0], *id014, *id014]
- name: L_Shoulder
  parent: L_Thorax
  pos: [-0.0155, 0.1192, 0.0577]
  geom:
    type: capsule
    radius: 0.0522
    fromto: [-0.0085, 0.0508, -0.0144, -0.034, 0.2033, -0.0577]
  density: 1000.0
  ref_mass: 1.97
  kp: 500.0
  kd: 50.0
  range_deg: [&id015 [-180.0, 180.0], *id015, *id015]
- name: L_Elbow
  parent: L_Shoulder
  pos: [-0.0425, 0.2541, -0.0722]
  geom:
    type: capsule
    radius: 0.0401
    fromto: [-0.0005, 0.0504, 0.0046, -0.002, 0.2016, 0.0186]
  density: 1000.0
  ref_mass: 1.037
  kp: 500.0
  kd: 50.0
  range_deg: [&id016 [-180.0, 180.0], *id016, *id016]
- name: L_Wrist
  parent: L_Elbow
  pos: [-0.0025, 0.252, 0.0232]
  geom:
    type: box
    half: [0.04, 0.0428, 0.0159]
    at: [-0.0031, 0.0523, -0.0013]
  density: 1198.3
  ref_mass: 0.261
  kp: 300.0
  kd: 30.0
  range_deg: [&id017 [-180.0, 180.0], *id017, *id017]
- name: L_Index1
  parent: L_Wrist
  pos: [0.0194, 0.1019, -0.0087]
  geom:
    type: capsule
    radius: 0.0091
    fromto: [0.0006, 0.0064, 0.0004, 0.0024, 0.0256, 0.0018]
  density: 1000.0
  ref_mass: 0.008
  kp: 100.0
  kd: 10.0
  range_deg: [[-90.0, 20.0], [-0.1, 0.1], [-20.0, 20.0]]
- name: L_Index2
  parent: L_Index1
  pos: [0.003, 0.0319, 0.0022]
  geom:
    type: capsule
    radius: 0.0076
    fromto: [0.0, 0.0045, -0.0005, 0.0, 0.018, -0.0019]
  density: 1000.0
  ref_mass: 0.004
  kp: 100.0
  kd: 10.0
  range_deg: [[-100.0, 0.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: L_Index3
  parent: L_Index2
  pos: [0.0001, 0.0225, -0.0024]
  geom:
    type: capsule
    radius: 0.0064
    fromto: [0.0004, 0.0049, -0.0001, 0.0016, 0.0196, -0.0003]
  density: 1000.0
  ref_mass: 0.003
  kp: 100.0
  kd: 10.0
  range_deg: [[-80.0, 0.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: L_Middle1
  parent: L_Wrist
  pos: [-0.004, 0.1094, -0.0063]
  geom:
    type: capsule
    radius: 0.0094
    fromto: [-0.0008, 0.0061, 0.0002, -0.0032, 0.0245, 0.0006]
  density: 1000.0
  ref_mass: 0.009
  kp: 100.0
  kd: 10.0
  range_deg: [[-90.0, 20.0], [-0.1, 0.1], [-20.0, 20.0]]
- name: L_Middle2
  parent: L_Middle1
  pos: [-0.004, 0.0306, 0.0008]
  geom:
    type: capsule
    radius: 0.007
    fromto: [-0.0008, 0.0047, -0.0004, -0.0033, 0.0188, -0.0016]
  density: 1000.0
  ref_mass: 0.004
  kp: 100.0
  kd: 10.0
  range_deg: [[-100.0, 0.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: L_Middle3
  parent: L_Middle2
  pos: [-0.0041, 0.0235, -0.002]
  geom:
    type: capsule
    radius: 0.0061
    fromto: [-0.0004, 0.0051, -0.0, -0.0017, 0.0204, -0.0]
  density: 1000.0
  ref_mass: 0.003
  kp: 100.0
  kd: 10.0
  range_deg: [[-80.0, 0.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: L_Pinky1
  parent: L_Wrist
  pos: [-0.0437, 0.084, -0.0145]
  geom:
    type: capsule
    radius: 0.0067
    fromto: [-0.0024, 0.0031, -0.0002, -0.0096, 0.0124, -0.0009]
  density: 1000.0
  ref_mass: 0.003
  kp: 100.0
  kd: 10.0
  range_deg: [[-90.0, 20.0], [-0.1, 0.1], [-20.0, 20.0]]
- name: L_Pinky2
  parent: L_Pinky1
  pos: [-0.012, 0.0155, -0.0011]
  geom:
    type: capsule
    radius: 0.0065
    fromto: [-0.0022, 0.0031, -0.0003, -0.009, 0.0124, -0.0013]
  density: 1000.0
  ref_mass: 0.003
  kp: 100.0
  kd: 10.0
  range_deg: [[-100.0, 0.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: L_Pinky3
  parent: L_Pinky2
  pos: [-0.0112, 0.0155, -0.0017]
  geom:
    type: capsule
    radius: 0.005
    fromto: [-0.0018, 0.0035, 0.0001, -0.0074, 0.014, 0.0003]
  density: 1000.0
  ref_mass: 0.001
  kp: 100.0
  kd: 10.0
  range_deg: [[-80.0, 0.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: L_Ring1
  parent: L_Wrist
  pos: [-0.0273, 0.0974, -0.0093]
  geom:
    type: capsule
    radius: 0.008
    fromto: [-0.0011, 0.0056, 0.0003, -0.0042, 0.0224, 0.0012]
  density: 1000.0
  ref_mass: 0.006
  kp: 100.0
  kd: 10.0
  range_deg: [[-90.0, 20.0], [-0.1, 0.1], [-20.0, 20.0]]
- name: L_Ring2
  parent: L_Ring1
  pos: [-0.0053, 0.028, 0.0015]
  geom:
    type: capsule
    radius: 0.0074
    fromto: [-0.0014, 0.0046, -0.0003, -0.0057, 0.0183, -0.0012]
  density: 1000.0
  ref_mass: 0.004
  kp: 100.0
  kd: 10.0
  range_deg: [[-100.0, 0.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: L_Ring3
  parent: L_Ring2
  pos: [-0.0071, 0.0228, -0.0015]
  geom:
    type: capsule
    radius: 0.0057
    fromto: [-0.001, 0.005, 0.0001, -0.0041, 0.0199, 0.0004]
  density: 1000.0
  ref_mass: 0.002
  kp: 100.0
  kd: 10.0
  range_deg: [[-80.0, 0.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: L_Thumb1
  parent: L_Wrist
  pos: [0.0256, 0.0406, -0.018]
  geom:
    type: capsule
    radius: 0.012
    fromto: [0.005, 0.0034, 0.0002, 0.02, 0.0136, 0.0008]
  density: 1000.0
  ref_mass: 0.015
  kp: 100.0
  kd: 10.0
  range_deg: [[-45.0, 45.0], [-45.0, 130.0], [-30.0, 70.0]]
- name: L_Thumb2
  parent: L_Thumb1
  pos: [0.025, 0.017, 0.001]
  geom:
    type: capsule
    radius: 0.0095
    fromto: [0.0031, 0.0041, -0.001, 0.0124, 0.0164, -0.0041]
  density: 1000.0
  ref_mass: 0.008
  kp: 100.0
  kd: 10.0
  range_deg: [[-0.1, 0.1], [-0.1, 0.1], [-20.0, 55.0]]
- name: L_Thumb3
  parent: L_Thumb2
  pos: [0.0155, 0.0205, -0.0052]
  geom:
    type: capsule
    radius: 0.0087
    fromto: [0.0035, 0.0045, -0.0006, 0.014, 0.018, -0.0025]
  density: 1000.0
  ref_mass: 0.007
  kp: 100.0
  kd: 10.0
  range_deg: [[-0.1, 0.1], [-0.1, 0.1], [-15.0, 80.0]]
- name: R_Thorax
  parent: Chest
  pos: [-0.0134, -0.0477, 0.0843]
  geom:
    type: capsule
    radius: 0.0536
    fromto: [-0.0025, -0.0205, 0.0107, -0.0101, -0.0821, 0.0428]
  density: 1000.0
  ref_mass: 1.276
  kp: 500.0
  kd: 50.0
  range_deg: [&id018 [-180.0, 180.0], *id018, *id018]
- name: R_Shoulder
  parent: R_Thorax
  pos: [-0.0127, -0.1026, 0.0535]
  geom:
    type: capsule
    radius: 0.0521
    fromto: [-0.0053, -0.0542, -0.0073, -0.0212, -0.2169, -0.0292]
  density: 1000.0
  ref_mass: 1.999
  kp: 500.0
  kd: 50.0
  range_deg: [&id019 [-180.0, 180.0], *id019, *id019]
- name: R_Elbow
  parent: R_Shoulder
  pos: [-0.0265, -0.2711, -0.0365]
  geom:
    type: capsule
    radius: 0.0404
    fromto: [-0.0031, -0.0499, -0.0009, -0.0123, -0.1994, -0.0036]
  density: 1000.0
  ref_mass: 1.044
  kp: 500.0
  kd: 50.0
  range_deg: [&id020 [-180.0, 180.0], *id020, *id020]
- name: R_Wrist
  parent: R_Elbow
  pos: [-0.0153, -0.2493, -0.0045]
  geom:
    type: box
    half: [0.04, 0.0402, 0.0159]
    at: [-0.0029, -0.0537, -0.0044]
  density: 1230.8
  ref_mass: 0.252
  kp: 300.0
  kd: 30.0
  range_deg: [&id021 [-180.0, 180.0], *id021, *id021]
- name: R_Index1
  parent: R_Wrist
  pos: [0.0196, -0.0999, -0.0118]
  geom:
    type: capsule
    radius: 0.0091
    fromto: [0.0006, -0.0064, 0.0004, 0.0024, -0.0256, 0.0018]
  density: 1000.0
  ref_mass: 0.008
  kp: 100.0
  kd: 10.0
  range_deg: [[-20.0, 90.0], [-0.1, 0.1], [-20.0, 20.0]]
- name: R_Index2
  parent: R_Index1
  pos: [0.003, -0.0319, 0.0022]
  geom:
    type: capsule
    radius: 0.0076
    fromto: [0.0, -0.0045, -0.0005, 0.0, -0.018, -0.0019]
  density: 1000.0
  ref_mass: 0.004
  kp: 100.0
  kd: 10.0
  range_deg: [[0.0, 100.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: R_Index3
  parent: R_Index2
  pos: [0.0001, -0.0225, -0.0023]
  geom:
    type: capsule
    radius: 0.0067
    fromto: [0.0004, -0.0041, -0.0001, 0.0016, -0.0164, -0.0003]
  density: 1000.0
  ref_mass: 0.003
  kp: 100.0
  kd: 10.0
  range_deg: [[0.0, 80.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: R_Middle1
  parent: R_Wrist
  pos: [-0.0037, -0.1074, -0.0094]
  geom:
    type: capsule
    radius: 0.0094
    fromto: [-0.0008, -0.0061, 0.0002, -0.0032, -0.0245, 0.0006]
  density: 1000.0
  ref_mass: 0.009
  kp: 100.0
  kd: 10.0
  range_deg: [[-20.0, 90.0], [-0.1, 0.1], [-20.0, 20.0]]
- name: R_Middle2
  parent: R_Middle1
  pos: [-0.004, -0.0306, 0.0008]
  geom:
    type: capsule
    radius: 0.007
    fromto: [-0.0008, -0.0047, -0.0004, -0.0033, -0.0188, -0.0016]
  density: 1000.0
  ref_mass: 0.004
  kp: 100.0
  kd: 10.0
  range_deg: [[0.0, 100.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: R_Middle3
  parent: R_Middle2
  pos: [-0.0041, -0.0235, -0.002]
  geom:
    type: capsule
    radius: 0.0064
    fromto: [-0.0004, -0.0043, -0.0, -0.0017, -0.0172, -0.0]
  density: 1000.0
  ref_mass: 0.003
  kp: 100.0
  kd: 10.0
  range_deg: [[0.0, 80.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: R_Pinky1
  parent: R_Wrist
  pos: [-0.0435, -0.082, -0.0176]
  geom:
    type: capsule
    radius: 0.0067
    fromto: [-0.0024, -0.0031, -0.0002, -0.0096, -0.0124, -0.0009]
  density: 1000.0
  ref_mass: 0.003
  kp: 100.0
  kd: 10.0
  range_deg: [[-20.0, 90.0], [-0.1, 0.1], [-20.0, 20.0]]
- name: R_Pinky2
  parent: R_Pinky1
  pos: [-0.012, -0.0155, -0.0011]
  geom:
    type: capsule
    radius: 0.0065
    fromto: [-0.0022, -0.0031, -0.0003, -0.009, -0.0124, -0.0013]
  density: 1000.0
  ref_mass: 0.003
  kp: 100.0
  kd: 10.0
  range_deg: [[0.0, 100.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: R_Pinky3
  parent: R_Pinky2
  pos: [-0.0112, -0.0155, -0.0017]
  geom:
    type: capsule
    radius: 0.0052
    fromto: [-0.0018, -0.0027, 0.0001, -0.0074, -0.0108, 0.0003]
  density: 1000.0
  ref_mass: 0.001
  kp: 100.0
  kd: 10.0
  range_deg: [[0.0, 80.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: R_Ring1
  parent: R_Wrist
  pos: [-0.0271, -0.0954, -0.0124]
  geom:
    type: capsule
    radius: 0.008
    fromto: [-0.0011, -0.0056, 0.0003, -0.0042, -0.0224, 0.0012]
  density: 1000.0
  ref_mass: 0.006
  kp: 100.0
  kd: 10.0
  range_deg: [[-20.0, 90.0], [-0.1, 0.1], [-20.0, 20.0]]
- name: R_Ring2
  parent: R_Ring1
  pos: [-0.0053, -0.028, 0.0015]
  geom:
    type: capsule
    radius: 0.0074
    fromto: [-0.0014, -0.0046, -0.0003, -0.0057, -0.0183, -0.0012]
  density: 1000.0
  ref_mass: 0.004
  kp: 100.0
  kd: 10.0
  range_deg: [[0.0, 100.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: R_Ring3
  parent: R_Ring2
  pos: [-0.0071, -0.0228, -0.0015]
  geom:
    type: capsule
    radius: 0.006
    fromto: [-0.001, -0.0042, 0.0001, -0.0041, -0.0167, 0.0004]
  density: 1000.0
  ref_mass: 0.002
  kp: 100.0
  kd: 10.0
  range_deg: [[0.0, 80.0], [-0.1, 0.1], [-0.1, 0.1]]
- name: R_Thumb1
  parent: R_Wrist
  pos: [0.0259, -0.0386, -0.0211]
  geom:
    type: capsule
    radius: 0.012
    fromto: [0.005, -0.0034, 0.0002, 0.02, -0.0136, 0.0008]
  density: 1000.0
  ref_mass: 0.015
  kp: 100.0
  kd: 10.0
  range_deg: [[-45.0, 45.0], [-45.0, 130.0], [-70.0, 30.0]]
- name: R_Thumb2
  parent: R_Thumb1
  pos: [0.025, -0.017, 0.001]
  geom:
    type: capsule
    radius: 0.0095
    fromto: [0.0031, -0.0041, -0.001, 0.0124, -0.0164, -0.0041]
  density: 1000.0
  ref_mass: 0.008
  kp: 100.0
  kd: 10.0
  range_deg: [[-0.1, 0.1], [-0.1, 0.1], [-55.0, 20.0]]
- name: R_Thumb3
  parent: R_Thumb2
  pos: [0.0155, -0.0205, -0.0052]
  geom:
    type: capsule
    radius: 0.009
    fromto: [0.0035, -0.0037, -0.0006, 0.014, -0.0148, -0.0025]
  density: 1000.0
  ref_mass: 0.007
  kp: 100.0
  kd: 10.0
  range_deg: [[-0.1, 0.1], [-0.1, 0.1], [-80.0, 15.0]]

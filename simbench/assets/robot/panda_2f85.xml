<!--
  Franka Emika Panda arm + Robotiq 2F-85 gripper + wrist RGB-D camera (D435i-like).
  Authored by hand for simbench from primitives only (no meshes).

  Sources of numbers
  - Kinematics: Franka Control Interface documentation, modified (Craig) DH table:
      d1=0.333, d3=0.316, d5=0.384, flange d=0.107; a=0.0825 (row 4), a=-0.0825 (row 5),
      a=0.088 (row 7); alphas 0,-pi/2,pi/2,pi/2,-pi/2,pi/2,pi/2 (rows 1..7). In each row a
      and alpha act before the row's joint rotation (Craig's a_{i-1}, alpha_{i-1}).
    Body i frame = RotX(alpha) TransX(a) RotZ(q_i) TransZ(d), so each body below has
      pos  = RotX(alpha) * (a, 0, d)   and   quat = RotX(alpha),
    with the hinge on the body's z axis (RotZ and TransZ commute).
  - Joint position / torque limits: Franka datasheet (87 N m joints 1-4, 12 N m joints 5-7).
  - Link masses and centres of mass: Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca,
    "Dynamic identification of the Franka Emika Panda robot with retrieval of feasible
    parameters using penalty-based optimization", IEEE RA-L 2019. Only the diagonal of the
    identified inertia tensors is kept (off-diagonal terms are small; gravity is compensated
    anyway). Link 1's identified Ixx/Iyy (~0.70 kg m^2, not physically plausible for a 5 kg
    link of ~6 cm radius and barely excited by identification since joint 1 only spins about
    z) are replaced by a solid-cylinder estimate (r 0.06 m, h 0.30 m).
  - Robotiq 2F-85 datasheet: stroke 0-85 mm, grip force 20-235 N, speed 20-150 mm/s,
    mass ~0.925 kg, pads 22 mm wide. Housing ~75 mm diameter near the coupling.
  - Intel RealSense D435i datasheet: body 90 x 25 x 25 mm, 72 g; colour stream at 640x480 has
    fx ~= fy ~= 615 px, so fovy = 2 atan(240 / 615) = 42.6 deg.

  Collision convention (docs/ARCHITECTURE.md): collision primitives are geom group 3
  (not rendered); visual primitives are group 1 with contype = conaffinity = 0.
  Robot collision bits:
  - arm links (link0..link7): contype=2, conaffinity=1. Two arm geoms never collide with each
    other ((2&1)|(2&1) = 0), so the arm moves freely through its joint range even though the
    primitives are coarser than the real shells; arm links still collide with the scene
    (scene geoms use the default contype=conaffinity=1).
  - hand, camera and fingers: contype=1, conaffinity=1. They collide with the table,
    objects, bin and with the arm links (a wrist folded onto the forearm is a real contact),
    except the pairs listed in <contact> below.
-->
<mujoco model="panda_2f85">
  <compiler angle="radian" autolimits="true"/>

  <!--
    timestep 0.002 s: standard for manipulation in MuJoCo; the stiffest loops (finger slide,
    arm servos) are stable at this step with the implicit damping of implicitfast. A 4 ms step
    would halve the physics (0.15 -> 0.07 s per table4 attempt) and holds a grasp as well (hold
    test below: 0.40 / 0.42 mm), but the arm then stalls in some fast wrist rotations: in a
    table4 oracle run 11 of 175 attempts ended blocked in the rotate with nothing touched, the
    same grasps from the same states that execute at 2 ms.
    implicitfast: integrates joint damping and actuator velocity gains (kv) implicitly, so the
    heavily damped finger slides and the servo damping cannot go unstable.
    cone=elliptic + impratio=10: elliptic friction cones model Coulomb friction exactly (no
    pyramid facets), and impratio > 1 makes friction constraints stiffer than normal ones, which
    removes most of the soft-contact "creep" that lets a held object slide out of a grasp.
    noslip off (0 iterations): the noslip post-solve projection would remove the last residual
    drift, but it makes a cluttered-scene step 2.4x slower (122 vs 51 us at rest) for < 0.1 mm
    less slip in the hold test below, and oracle episodes succeed as often without it (56/56).
    Measured with the 0.5 kg box hold of tests/test_gripper.py (box motion in the TCP frame,
    during the 20 cm lift / then during the 2 s hold): these settings 0.44 / 0.07 mm;
    with noslip_iterations=5 0.43 / 0.00 mm; impratio=1 and noslip off 0.69 / 0.68 mm (steady creep);
    pyramidal cones 1.85 / 2.55 mm with a chattering grip.
    sleep enabled (MuJoCo island sleeping, default sleep_tolerance): a free object whose island
    has moved slower than the tolerance for mjMINAWAKE steps drops out of the step until a
    contact, a constraint or a written qpos/qvel wakes it. The arm's tree has actuators, so it
    never sleeps, and neither does anything touching it (a held object is in its island).
    The objects resting on the table stop costing contacts: 48 -> 4 per control period on
    table4, physics per attempt 0.50 -> 0.20 s (`simbench bench attempt`, docs/scale.md).
  -->
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10">
    <flag sleep="enable"/>
  </option>

  <asset>
    <material name="panda_white" rgba="0.95 0.95 0.95 1" specular="0.4" shininess="0.5"/>
    <material name="panda_grey" rgba="0.30 0.30 0.32 1" specular="0.3" shininess="0.4"/>
    <material name="panda_black" rgba="0.12 0.12 0.12 1" specular="0.2" shininess="0.3"/>
    <material name="robotiq_dark" rgba="0.16 0.16 0.17 1" specular="0.3" shininess="0.4"/>
    <material name="aluminium" rgba="0.68 0.69 0.71 1" specular="0.6" shininess="0.6"/>
    <material name="pad_rubber" rgba="0.05 0.05 0.05 1" specular="0.05" shininess="0.1"/>
    <material name="camera_body" rgba="0.25 0.26 0.28 1" specular="0.3" shininess="0.4"/>
    <material name="camera_glass" rgba="0.02 0.02 0.04 1" specular="0.8" shininess="0.9"/>
  </asset>

  <default>
    <default class="panda">
      <!--
        armature 0.1 kg m^2: reflected rotor inertia of a geared joint (order of magnitude of
        the Panda's), it also floors the joint inertia of the light wrist links so the servo
        gains below are well conditioned at dt=0.002. damping is small joint friction.
      -->
      <joint axis="0 0 1" armature="0.1" damping="1"/>
      <!-- Position servos; gains overridden per joint group below. -->
      <position forcelimited="true"/>
      <default class="visual">
        <geom group="1" contype="0" conaffinity="0" density="0" material="panda_white"/>
        <default class="visual_grey">
          <geom material="panda_grey"/>
        </default>
        <default class="visual_black">
          <geom material="panda_black"/>
        </default>
      </default>
      <default class="collision">
        <geom group="3" contype="2" conaffinity="1" density="0" rgba="0.8 0.3 0.3 0.5"/>
      </default>
      <!--
        Shoulder and elbow joints: kp 3000 N m/rad, kv 180 N m s/rad. kv is chosen for
        damping ratio >= 1 at the largest joint inertia these joints see (~2.5 kg m^2 incl.
        armature, arm stretched): 180 / (2 sqrt(3000 * 2.5)) = 1.04, and strongly overdamped
        at small inertia, so there is no overshoot anywhere in the workspace. The lag behind a
        moving target is v * kv / kp = 0.06 s * v. 87 N m saturates at 0.03 rad of error, so a
        big step becomes a torque-limited move that the damping brakes without overshoot.
      -->
      <default class="arm_big">
        <position kp="3000" kv="180" forcerange="-87 87"/>
      </default>
      <!--
        Wrist joints: kp 400 N m/rad, kv 30 N m s/rad; inertia ~0.12..0.2 kg m^2 (mostly the
        0.1 armature) gives damping ratio 1.7..2.2. 12 N m saturates at 0.03 rad of error.
      -->
      <default class="arm_small">
        <position kp="400" kv="30" forcerange="-12 12"/>
      </default>
    </default>

    <default class="gripper">
      <default class="gripper_visual">
        <geom group="1" contype="0" conaffinity="0" density="0" material="robotiq_dark"/>
      </default>
      <default class="gripper_collision">
        <geom group="3" contype="1" conaffinity="1" density="0" rgba="0.3 0.3 0.8 0.5"/>
      </default>
      <!--
        Finger slide: the 2F-85 four-bar linkage keeps the pads parallel; here it is reduced to
        a prismatic joint per finger (pads stay parallel as on the real gripper; the real
        fingertip's small arc along the approach axis, a few mm over the stroke, is ignored).
        q = 0 closed (pad face on the gripper axis), q = 0.0425 fully open (85 mm opening).
        damping 2000 N s/m per finger: with the 100 N actuator limit the free closing speed is
        2 * 100 / 2000 = 0.1 m/s of opening, inside the 2F-85's 20-150 mm/s.
        armature 1.0 kg: reflected inertia of the non-backdrivable screw/worm drive (a rotor of
        ~1e-6 kg m^2 behind a 1 mm-lead screw reflects ~40 kg, so 1 kg is conservative). It is
        also needed numerically: MuJoCo solves contacts with the bare mass matrix and applies
        the (implicit) damping afterwards, so damping * dt / mass must stay O(1); with the
        80 g finger alone (ratio 50) the pad contact falls into a 2 Hz penetrate-and-release
        cycle of ~3 mm, with 1.08 kg (ratio 3.7) it holds steadily.
      -->
      <joint type="slide" axis="0 1 0" range="0 0.0425" damping="2000" armature="1.0"/>
      <!--
        Pads: silicone-like elastomer, 0.01 m torsional friction (condim 4: resists the object
        spinning about the grip axis; 0.01 m ~ effective radius of a 22 x 35 mm pad patch).
        Sliding friction 1.0 here is the pad against the table, the bin and other non-object
        geoms (dry rubber on solids, CRC Handbook via GraspIt!'s table); while a pad touches an
        object the executor sets it to that object's pad-object value
        (simbench/world/materials.py PAD_FRICTION: 0.6 glass ... 1.0 cardboard).
        priority=1: pad friction / solref / solimp win over the object's in every pad contact.
        solref 0.01 s time constant, critical damping, and solimp 0.95..0.99 over 1 mm: stiffer
        than MuJoCo's defaults (0.02 s; 0.9..0.95), still 5 timesteps so it is stable. Measured
        on a 0.5 kg, 60 mm box (tests/test_gripper.py): each pad sinks 0.3 mm at 100 N (1.25 mm
        with the defaults) and the box sags 0.4 mm in the grasp when lifted (0.9 mm with the
        defaults); no creep during the 2 s hold.
      -->
      <default class="pad">
        <geom type="box" group="3" contype="1" conaffinity="1" density="0" condim="4"
              priority="1" friction="1.0 0.01 0.0001" solref="0.01 1"
              solimp="0.95 0.99 0.001 0.5 2" rgba="0.3 0.8 0.3 0.5"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- link0: the base, fixed at the world origin (the scene places the table top at z=0). -->
    <body name="link0" childclass="panda">
      <inertial pos="-0.041 0 0.05" mass="2.9" diaginertia="0.010 0.014 0.013"/>
      <geom class="visual" type="cylinder" size="0.075 0.07" pos="0 0 0.07"/>
      <geom class="visual_grey" type="box" size="0.085 0.085 0.035" pos="-0.065 0 0.035"/>
      <geom class="collision" type="cylinder" size="0.075 0.07" pos="0 0 0.07"/>
      <geom class="collision" type="box" size="0.085 0.085 0.035" pos="-0.065 0 0.035"/>

      <!-- link1: alpha 0, a 0, d 0.333 -->
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684" diaginertia="0.042 0.042 0.009117"/>
        <joint name="joint1" range="-2.8973 2.8973"/>
        <geom class="visual" type="capsule" fromto="0 0 -0.19 0 0 -0.06" size="0.06"/>
        <geom class="visual_grey" type="cylinder" size="0.061 0.004" pos="0 0 -0.19"/>
        <geom class="collision" type="capsule" fromto="0 0 -0.19 0 0 -0.06" size="0.06"/>

        <!-- link2: alpha -pi/2, a 0, d 0 -->
        <body name="link2" quat="0.70710678 -0.70710678 0 0" gravcomp="1">
          <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926"
                    diaginertia="0.007962 0.02811 0.025995"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom class="visual" type="cylinder" size="0.06 0.06"/>
          <geom class="visual_grey" type="cylinder" size="0.045 0.0615"/>
          <geom class="visual" type="capsule" fromto="0 0 0 0 -0.19 0" size="0.06"/>
          <geom class="collision" type="cylinder" size="0.06 0.06"/>
          <geom class="collision" type="capsule" fromto="0 0 0 0 -0.19 0" size="0.06"/>

          <!-- link3: alpha pi/2, a 0, d 0.316 -> pos (0, -0.316, 0) -->
          <body name="link3" pos="0 -0.316 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
            <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604"
                      diaginertia="0.037242 0.036155 0.01083"/>
            <joint name="joint3" range="-2.8973 2.8973"/>
            <geom class="visual" type="capsule" fromto="0 0 -0.12 0 0 -0.02" size="0.06"/>
            <geom class="visual_grey" type="cylinder" size="0.061 0.004" pos="0 0 -0.12"/>
            <geom class="visual" type="capsule" fromto="0 0 -0.02 0.0825 0 0" size="0.055"/>
            <geom class="collision" type="capsule" fromto="0 0 -0.12 0 0 -0.02" size="0.06"/>
            <geom class="collision" type="capsule" fromto="0 0 -0.02 0.0825 0 0" size="0.055"/>

            <!-- link4: alpha pi/2, a 0.0825, d 0 -> pos (0.0825, 0, 0) -->
            <body name="link4" pos="0.0825 0 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
              <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895"
                        diaginertia="0.025853 0.019552 0.028323"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom class="visual" type="cylinder" size="0.056 0.06"/>
              <geom class="visual_grey" type="cylinder" size="0.042 0.0615"/>
              <geom class="visual" type="capsule" fromto="0 0 0 -0.0825 0.09 0" size="0.055"/>
              <geom class="collision" type="cylinder" size="0.056 0.06"/>
              <geom class="collision" type="capsule" fromto="0 0 0 -0.0825 0.09 0" size="0.055"/>

              <!-- link5: alpha -pi/2, a -0.0825, d 0.384 -> pos (-0.0825, 0.384, 0) -->
              <body name="link5" pos="-0.0825 0.384 0" quat="0.70710678 -0.70710678 0 0"
                    gravcomp="1">
                <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946"
                          diaginertia="0.035549 0.029474 0.008627"/>
                <joint name="joint5" range="-2.8973 2.8973"/>
                <geom class="visual" type="capsule" fromto="0 0 -0.29 0 0 -0.1" size="0.055"/>
                <geom class="visual_grey" type="cylinder" size="0.056 0.004" pos="0 0 -0.2"/>
                <geom class="visual" type="capsule" fromto="0 0 -0.1 0 0.035 -0.04" size="0.045"/>
                <geom class="collision" type="capsule" fromto="0 0 -0.29 0 0 -0.1" size="0.055"/>
                <geom class="collision" type="capsule" fromto="0 0 -0.1 0 0.035 -0.04" size="0.045"/>

                <!-- link6: alpha pi/2, a 0, d 0 -->
                <body name="link6" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                  <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555"
                            diaginertia="0.001964 0.004354 0.005433"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <geom class="visual" type="cylinder" size="0.05 0.055" pos="0 0 -0.005"/>
                  <geom class="visual_grey" type="cylinder" size="0.038 0.0565" pos="0 0 -0.005"/>
                  <geom class="visual" type="capsule" fromto="0 0 0 0.088 0 0" size="0.045"/>
                  <geom class="visual" type="cylinder" size="0.045 0.03" pos="0.088 0.01 0"
                        quat="0.70710678 0.70710678 0 0"/>
                  <geom class="collision" type="cylinder" size="0.05 0.055" pos="0 0 -0.005"/>
                  <geom class="collision" type="capsule" fromto="0 0 0 0.088 0 0" size="0.045"/>
                  <geom class="collision" type="cylinder" size="0.045 0.03" pos="0.088 0.01 0"
                        quat="0.70710678 0.70710678 0 0"/>

                  <!-- link7: alpha pi/2, a 0.088, d 0 -> pos (0.088, 0, 0) -->
                  <body name="link7" pos="0.088 0 0" quat="0.70710678 0.70710678 0 0" gravcomp="1">
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.7355"
                              diaginertia="0.012516 0.010027 0.004815"/>
                    <joint name="joint7" range="-2.8973 2.8973"/>
                    <geom class="visual" type="cylinder" size="0.045 0.04" pos="0 0 0.06"/>
                    <geom class="visual_black" type="cylinder" size="0.0455 0.006" pos="0 0 0.03"/>
                    <geom class="visual_grey" type="cylinder" size="0.0315 0.0035" pos="0 0 0.1035"/>
                    <geom class="collision" type="cylinder" size="0.045 0.045" pos="0 0 0.055"/>
                    <!-- Panda flange: link7 frame translated 0.107 along z (DH "flange" row). -->
                    <site name="flange" pos="0 0 0.107" size="0.005" group="4"/>

                    <!--
                      Gripper mount: Franka-hand convention, hand frame = flange rotated -pi/4
                      about flange z, so that with q7 = +pi/4 the fingers close along the base's
                      y axis in the usual "ready" poses. Hand frame: z = approach direction.
                      Gripper numbers (flange-relative, along hand z): ISO-flange coupling
                      0..13 mm; housing 13..75 mm (75 mm diameter); palm plate 75..85 mm;
                      fingers from the palm to the fingertip at 150 mm; pads 115..150 mm, so the
                      TCP (pad centres) sits 132.5 mm from the flange.
                    -->
                    <body name="hand" pos="0 0 0.107" quat="0.92387953 0 0 -0.38268343"
                          childclass="gripper" gravcomp="1">
                      <!-- 2F-85 housing + coupling (~0.8 kg) and the D435i (72 g) at +x. -->
                      <inertial pos="0.005 0 0.045" mass="0.87" diaginertia="0.0012 0.0012 0.0008"/>
                      <geom class="gripper_visual" type="cylinder" size="0.0375 0.0065"
                            pos="0 0 0.0065" material="aluminium"/>
                      <geom class="gripper_visual" type="cylinder" size="0.0375 0.031" pos="0 0 0.044"/>
                      <geom class="gripper_visual" type="box" size="0.022 0.05 0.005" pos="0 0 0.080"
                            material="aluminium"/>
                      <geom class="gripper_collision" type="cylinder" size="0.0375 0.0375"
                            pos="0 0 0.0375"/>
                      <geom class="gripper_collision" type="box" size="0.022 0.05 0.005" pos="0 0 0.080"/>

                      <!--
                        Wrist camera (D435i-like) on a bracket at +x of the hand, 65 mm off the
                        approach axis (75 mm housing radius 37.5 mm + half the 25 mm camera body
                        + clearance), optical centre 47.5 mm from the flange. It looks along
                        +z_hand (the approach axis, no tilt). Camera frame (MuJoCo: looks along
                        its -z, +y is image up): x_cam = +y_hand (image right = finger closing
                        axis, the wide image side), y_cam = +x_hand (image up = away from the
                        gripper axis: the fingers lie beyond the bottom edge, outside the 21.3
                        deg vertical half-FOV), z_cam = -z_hand.
                      -->
                      <geom class="gripper_visual" type="box" size="0.0125 0.045 0.0125"
                            pos="0.065 0 0.035" material="camera_body"/>
                      <geom class="gripper_visual" type="box" size="0.016 0.012 0.018"
                            pos="0.045 0 0.030" material="aluminium"/>
                      <geom class="gripper_visual" type="cylinder" size="0.006 0.0005"
                            pos="0.065 0 0.0475" material="camera_glass"/>
                      <geom name="wrist_camera_collision" class="gripper_collision" type="box"
                            size="0.0125 0.045 0.0125" pos="0.065 0 0.035"/>
                      <camera name="wrist" pos="0.065 0 0.0475" xyaxes="0 1 0 1 0 0" fovy="42.6"/>

                      <!--
                        Tool centre point: midway between the pad centres. Frame: z = approach,
                        y = closing axis (from right pad to left pad), x = y cross z.
                      -->
                      <site name="tcp" pos="0 0 0.1325" size="0.004" group="4" rgba="1 0 0 1"/>

                      <!--
                        Fingers: identical bodies, the right one turned pi about z. Each finger:
                        pad (22 mm wide along x, 35 mm along the approach axis, 8 mm thick) with
                        its grip face at y = q, backed by a 70 mm finger link.
                      -->
                      <body name="left_finger" gravcomp="1">
                        <inertial pos="0 0.014 0.11" mass="0.08" diaginertia="3.7e-5 3.5e-5 7e-6"/>
                        <joint name="left_finger_joint"/>
                        <geom class="gripper_visual" type="box" size="0.0125 0.006 0.035"
                              pos="0 0.014 0.115"/>
                        <geom class="gripper_visual" type="box" size="0.011 0.004 0.0175"
                              pos="0 0.004 0.1325" material="pad_rubber"/>
                        <geom class="gripper_collision" type="box" size="0.0125 0.006 0.035"
                              pos="0 0.014 0.115"/>
                        <geom name="left_pad" class="pad" size="0.011 0.004 0.0175"
                              pos="0 0.004 0.1325"/>
                      </body>
                      <body name="right_finger" quat="0 0 0 1" gravcomp="1">
                        <inertial pos="0 0.014 0.11" mass="0.08" diaginertia="3.7e-5 3.5e-5 7e-6"/>
                        <joint name="right_finger_joint"/>
                        <geom class="gripper_visual" type="box" size="0.0125 0.006 0.035"
                              pos="0 0.014 0.115"/>
                        <geom class="gripper_visual" type="box" size="0.011 0.004 0.0175"
                              pos="0 0.004 0.1325" material="pad_rubber"/>
                        <geom class="gripper_collision" type="box" size="0.0125 0.006 0.035"
                              pos="0 0.014 0.115"/>
                        <geom name="right_pad" class="pad" size="0.011 0.004 0.0175"
                              pos="0 0.004 0.1325"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- The 2F-85 housing sits right against link6's joint-7 housing at every q7. -->
    <exclude body1="link6" body2="hand"/>
    <!-- Closed pads touch each other; the joint limit at q = 0 already ends the stroke. -->
    <exclude body1="left_finger" body2="right_finger"/>
  </contact>

  <tendon>
    <!-- Length of this tendon = q_left + q_right = pad-face separation (the opening), metres. -->
    <fixed name="opening">
      <joint joint="left_finger_joint" coef="1"/>
      <joint joint="right_finger_joint" coef="1"/>
    </fixed>
  </tendon>

  <equality>
    <!-- Both fingers move together, as the 2F-85's single-motor linkage makes them. -->
    <joint joint1="left_finger_joint" joint2="right_finger_joint" polycoef="0 1 0 0 0"
           solref="0.005 1"/>
  </equality>

  <actuator>
    <position name="actuator1" joint="joint1" class="arm_big" ctrlrange="-2.8973 2.8973"/>
    <position name="actuator2" joint="joint2" class="arm_big" ctrlrange="-1.7628 1.7628"/>
    <position name="actuator3" joint="joint3" class="arm_big" ctrlrange="-2.8973 2.8973"/>
    <position name="actuator4" joint="joint4" class="arm_big" ctrlrange="-3.0718 -0.0698"/>
    <position name="actuator5" joint="joint5" class="arm_small" ctrlrange="-2.8973 2.8973"/>
    <position name="actuator6" joint="joint6" class="arm_small" ctrlrange="-0.0175 3.7525"/>
    <position name="actuator7" joint="joint7" class="arm_small" ctrlrange="-2.8973 2.8973"/>
    <!--
      Gripper: ctrl = commanded opening (m). Position servo on the opening tendon,
      kp 10000 N/m so the force limit is reached for any object wider than 10 mm when commanded
      closed (ctrl 0); force limit 100 N = grip force per pad, within the 2F-85's 20-235 N range
      (about 40 % of maximum, a common setting for mixed household objects).
    -->
    <position name="gripper" tendon="opening" kp="10000" ctrlrange="0 0.085"
              forcelimited="true" forcerange="-100 100"/>
  </actuator>
</mujoco>

<!--
  Ball and beam driven by a geared DC motor through a four-bar linkage (bbmujoco).

  World frame: x along the level beam toward its free end, z up, origin at the beam pivot.
  Every hinge turns about -y, so a positive angle is counter-clockwise seen from -y (from the
  front): the beam hinge reads alpha (free end up), the gear hinge reads theta (the motor's
  output angle), the lever hinge, relative to the gear arm, reads -(beta + theta).

  The values are the report's defaults (bbsetup.m); bbmujoco applies a BallBeamParams to this
  file through MjSpec, and a test holds the two equal.
-->
<mujoco model="ballbeam">
  <compiler angle="radian" autolimits="true"/>

  <!-- 1 ms physics; implicitfast treats the motor's back-emf damping implicitly. -->
  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <default class="ballbeam">
      <joint type="hinge" axis="0 -1 0" damping="0" armature="0" limited="false"/>
      <!-- Stiff contact and loop closure: MuJoCo's default solimp is a few per cent soft,
           which lets the ball's weight reach the beam only partly (see docs/mujoco.md#contact-stiffness). -->
      <equality solref="0.002 1" solimp="0.9999 0.9999 0.001"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
        <!-- The rig's look (channel walls, sensor, gear disc, pins): drawn only; a test
             holds the physics equal with and without them. -->
        <default class="rig"/>
      </default>
      <default class="contact">
        <geom contype="1" conaffinity="1" group="0" condim="3" friction="1 0 0"
              solref="0.002 1" solimp="0.9999 0.9999 0.001" density="0"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="aluminium" rgba="0.6 0.62 0.66 1" specular="0.4" shininess="0.5"/>
    <material name="steel" rgba="0.3 0.32 0.36 1" specular="1" shininess="0.9"/>
    <material name="dark" rgba="0.15 0.15 0.17 1"/>
    <material name="brass" rgba="0.82 0.64 0.3 1" specular="0.6" shininess="0.6"/>
    <material name="sensor_board" rgba="0.1 0.32 0.62 1"/>
    <material name="sensor_can" rgba="0.85 0.86 0.88 1" specular="0.6" shininess="0.5"/>
    <material name="marker" rgba="0.95 0.15 0.1 1" emission="0.4"/>
  </asset>

  <worldbody>
    <!-- Beam: 1 m aluminium channel hinged at its left end; the ball's centre path (z = 0 in
         the beam frame) runs through the pivot, so the channel's floor (the contact surface)
         is one ball radius below, and its walls rise to just below the ball's centre. -->
    <body name="beam" childclass="ballbeam">
      <joint name="beam_hinge"/>
      <inertial pos="0.5 0 0" mass="0.301" diaginertia="1e-08 0.02475 0.02475"/>
      <geom name="beam_surface" class="contact" type="box" size="0.5 0.0127 0.00635"
            pos="0.5 0 -0.02135" material="aluminium"/>
      <geom name="channel_front" class="rig" type="box" size="0.5 0.002 0.01035"
            pos="0.5 -0.0147 -0.01735" material="aluminium"/>
      <geom name="channel_back" class="rig" type="box" size="0.5 0.002 0.01035"
            pos="0.5 0.0147 -0.01735" material="aluminium"/>
      <geom name="channel_end" class="rig" type="box" size="0.002 0.0167 0.01035"
            pos="-0.002 0 -0.01735" material="aluminium"/>
      <!-- Axle of the pivot, on the hinge line, into the stand's bearing behind the beam. -->
      <geom name="pivot" class="visual" type="cylinder" size="0.008 0.0075" pos="0 0.0245 0"
            zaxis="0 1 0" material="dark"/>
      <!-- Clevis at the free end, where the lever's top pin joins the beam. -->
      <geom name="beam_end" class="rig" type="box" size="0.01 0.0037 0.01785"
            pos="0.998 0.02035 -0.00985" material="aluminium"/>
      <!-- Ultrasonic sensor at the pivot end, its two transducers aiming along the beam. -->
      <geom name="sensor_mount" class="rig" type="box" size="0.0135 0.0127 0.00635"
            pos="-0.0175 0 -0.02135" material="aluminium"/>
      <geom name="sensor_board" class="rig" type="box" size="0.002 0.023 0.011"
            pos="-0.031 0 0" material="sensor_board"/>
      <geom name="sensor_tx" class="rig" type="cylinder" size="0.008 0.006"
            pos="-0.023 -0.012 0" zaxis="1 0 0" material="sensor_can"/>
      <geom name="sensor_rx" class="rig" type="cylinder" size="0.008 0.006"
            pos="-0.023 0.012 0" zaxis="1 0 0" material="sensor_can"/>
    </body>

    <!-- Gear arm on the motor shaft, hinged below the beam's free end at (L - d, -A). The
         motor and gearbox inertia JM is the joint's armature. -->
    <body name="gear" childclass="ballbeam" pos="0.97 0 -0.2">
      <joint name="gear_hinge" armature="1.3184e-05"/>
      <inertial pos="0.015 0 0" mass="0.009020156" diaginertia="1e-08 0.0020006765149 0.0020006765149"/>
      <!-- The gear: a brass disc behind the linkage's plane, its arm in front, the hub on
           the gearbox's output shaft. -->
      <geom name="gear_arm" class="visual" type="capsule" size="0.005" fromto="0 0.04 0 0.03 0.04 0"
            material="dark"/>
      <geom name="gear_disc" class="rig" type="cylinder" size="0.042 0.003" pos="0 0.046 0"
            zaxis="0 1 0" material="brass"/>
      <geom name="gear_hub" class="visual" type="cylinder" size="0.009 0.008" pos="0 0.052 0"
            zaxis="0 1 0" material="dark"/>
      <!-- Lever: a 0.2 m rod from the gear tip to the beam's free end, a pin at each end. -->
      <body name="lever" pos="0.03 0 0">
        <joint name="lever_hinge"/>
        <inertial pos="0 0 0.1" mass="0.060134" diaginertia="0.000200452 0.000200452 1e-08"/>
        <geom name="lever_rod" class="visual" type="capsule" size="0.004"
              fromto="0 0.03 0 0 0.03 0.2" material="aluminium"/>
        <geom name="lever_pin_bottom" class="rig" type="cylinder" size="0.0035 0.01"
              pos="0 0.034 0" zaxis="0 1 0" material="steel"/>
        <geom name="lever_pin_top" class="rig" type="cylinder" size="0.0035 0.01"
              pos="0 0.028 0.2" zaxis="0 1 0" material="steel"/>
      </body>
    </body>

    <!-- Steel ball, kept in the beam's vertical plane by a planar joint set (slide x, slide z,
         spin about -y); it rolls on the beam through contact friction. -->
    <body name="ball" childclass="ballbeam">
      <joint name="ball_x" type="slide" axis="1 0 0"/>
      <joint name="ball_z" type="slide" axis="0 0 1"/>
      <joint name="ball_spin"/>
      <inertial pos="0 0 0" mass="0.11" diaginertia="9.99e-06 9.99e-06 9.99e-06"/>
      <geom name="ball" class="contact" type="sphere" size="0.015" material="steel"/>
    </body>

    <!-- The report's "ball tracking point": where the controller wants the ball, a red band
         across the channel's floor and walls (posed on the beam at r_ref by the replay;
         purely visual). -->
    <body name="reference_marker" mocap="true" pos="0.5 0 0">
      <geom name="reference_marker" class="visual" type="box" size="0.003 0.0127 0.0006"
            pos="0 0 -0.0144" material="marker"/>
      <geom name="reference_marker_front" class="rig" type="box" size="0.0035 0.0028 0.01115"
            pos="0 -0.0147 -0.01735" material="marker"/>
      <geom name="reference_marker_back" class="rig" type="box" size="0.0035 0.0028 0.01115"
            pos="0 0.0147 -0.01735" material="marker"/>
    </body>
  </worldbody>

  <equality>
    <!-- The four-bar loop: the lever's far end is pinned to the beam's free end. Built in the
         closed pose (qpos0), so the compiler derives the beam-side anchor. -->
    <connect name="loop_closure" class="ballbeam" body1="lever" body2="beam" anchor="0 0 0.2"/>
  </equality>

  <actuator>
    <!-- Voltage-driven DC motor at the gear: T = eta km (V - ke theta_dot) / RM. MuJoCo's
         dcmotor has no gearbox efficiency, so eta is folded into an effective resistance
         RM ke / (eta km) with K = ke (its torque is K (V - K omega) / R). bbmujoco swaps this
         for its own callback actuator unless --motor native. -->
    <dcmotor name="gear_motor" joint="gear_hinge" motorconst="0.1704083229064738 0.1704083229064738"
             resistance="1.4740742287899096"/>
  </actuator>

  <sensor>
    <!-- Encoder: the gear angle. Ultrasonic: the ball centre in the beam frame (x is r). -->
    <jointpos name="encoder" joint="gear_hinge"/>
    <framepos name="ball_position" objtype="body" objname="ball" reftype="body" refname="beam"/>
  </sensor>

  <keyframe>
    <!-- Level beam, gear at theta = 0, ball resting at mid-beam. -->
    <key name="level" qpos="0 0 0 0.5 0 0"/>
  </keyframe>
</mujoco>

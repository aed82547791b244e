<!-- The ball and beam as built, on a floor, with lights and named cameras (for viewing and
     rendering): the stand (base plate, pivot pillar and bearing) and the motor on its bracket
     are drawn only (class rig: no contact, no mass); the moving parts' look is in ballbeam.xml. -->
<mujoco model="ballbeam scene">
  <include file="ballbeam.xml"/>

  <statistic center="0.5 0 -0.1" extent="0.8"/>

  <visual>
    <global offwidth="1920" offheight="1088" azimuth="90" elevation="-10"/>
    <headlight diffuse="0.3 0.3 0.3" ambient="0.22 0.22 0.22" specular="0.1 0.1 0.1"/>
    <quality shadowsize="2048"/>
    <rgba haze="0.5 0.52 0.55 1"/>
  </visual>

  <asset>
    <!-- Mid greys: the machine stands out whether the page around the video is dark or light. -->
    <texture name="grid" type="2d" builtin="checker" rgb1="0.46 0.47 0.49" rgb2="0.42 0.43 0.45"
             width="512" height="512" mark="edge" markrgb="0.5 0.51 0.53"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
    <texture name="skybox" type="skybox" builtin="flat" rgb1="0.5 0.52 0.55" rgb2="0.5 0.52 0.55"
             width="64" height="384"/>
    <material name="base" rgba="0.24 0.25 0.27 1"/>
    <material name="stand" rgba="0.52 0.54 0.57 1" specular="0.4" shininess="0.4"/>
    <material name="motor" rgba="0.12 0.12 0.14 1" specular="0.5" shininess="0.6"/>
    <material name="gearbox" rgba="0.62 0.6 0.55 1" specular="0.4" shininess="0.4"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.5 -1.5 1.5" dir="0 1 -1" directional="true" diffuse="0.45 0.45 0.45"/>
    <light name="fill" pos="1.5 -0.5 1" dir="-1 0.4 -0.6" directional="true" diffuse="0.25 0.25 0.25"
           specular="0 0 0"/>
    <!-- The floor catches a ball that leaves the beam (its conaffinity meets the ball's
         contype; the linkage geoms collide with nothing). -->
    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 -0.4" material="floor"
          contype="2" conaffinity="1" condim="3"/>
    <!-- The stand: base plate on the floor, the pillar and the pivot's bearing behind the beam. -->
    <geom name="base_plate" class="rig" type="box" size="0.59 0.13 0.003" pos="0.49 0.06 -0.397"
          material="base"/>
    <geom name="pillar" class="rig" type="box" size="0.012 0.01 0.19" pos="0 0.045 -0.204"
          material="stand"/>
    <geom name="pillar_foot" class="rig" type="box" size="0.04 0.03 0.004" pos="0 0.045 -0.39"
          material="stand"/>
    <geom name="bearing" class="rig" type="cylinder" size="0.017 0.01" pos="0 0.042 0"
          zaxis="0 1 0" material="dark"/>
    <!-- The motor: gearbox and motor can behind the gear, on a bracket standing on the plate. -->
    <geom name="motor_bracket" class="rig" type="box" size="0.03 0.003 0.112"
          pos="0.97 0.062 -0.282" material="stand"/>
    <geom name="bracket_foot" class="rig" type="box" size="0.04 0.03 0.004" pos="0.97 0.08 -0.39"
          material="stand"/>
    <geom name="gearbox" class="rig" type="box" size="0.022 0.011 0.022" pos="0.97 0.076 -0.2"
          material="gearbox"/>
    <geom name="motor_can" class="rig" type="cylinder" size="0.018 0.032" pos="0.97 0.119 -0.2"
          zaxis="0 1 0" material="motor"/>
    <geom name="motor_cap" class="rig" type="cylinder" size="0.012 0.004" pos="0.97 0.155 -0.2"
          zaxis="0 1 0" material="dark"/>
    <camera name="front" pos="0.5 -1.2 0.3" xyaxes="1 0 0 0 0.3 1" fovy="40"/>
    <camera name="close" pos="1.38 -0.62 0.2" xyaxes="0.606 0.796 0 -0.246 0.187 0.951" fovy="40"/>
    <camera name="perspective" pos="1.4 -1.2 0.5" xyaxes="0.7 0.7 0 -0.25 0.25 0.93" fovy="45"/>
  </worldbody>
</mujoco>

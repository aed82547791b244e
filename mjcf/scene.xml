<!-- The ball and beam on a floor, with lights and named cameras (for viewing and rendering). -->
<mujoco model="ballbeam scene">
  <include file="ballbeam.xml"/>

  <statistic center="0.5 0 -0.1" extent="0.8"/>

  <visual>
    <global offwidth="1920" offheight="1088" azimuth="90" elevation="-10"/>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             width="512" height="512" mark="edge" markrgb="0.3 0.4 0.5"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0"
             width="512" height="3072"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.5 -1.5 1.5" dir="0 1 -1" directional="true"/>
    <!-- The floor catches a ball that leaves the beam (its conaffinity meets the ball's
         contype; the linkage geoms collide with nothing). -->
    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 -0.4" material="floor"
          contype="2" conaffinity="1" condim="3"/>
    <camera name="front" pos="0.5 -1.2 0.3" xyaxes="1 0 0 0 0.3 1" fovy="40"/>
    <camera name="close" pos="0.8 -0.6 0.15" xyaxes="1 0 0 0 0.3 1" fovy="40"/>
    <camera name="perspective" pos="1.4 -1.2 0.5" xyaxes="0.7 0.7 0 -0.25 0.25 0.93" fovy="45"/>
  </worldbody>
</mujoco>

<!-- A 2 kg differential-drive robot for linmpc's MuJoCo tutorial: a box chassis, two
     velocity-controlled wheels (radius 0.1 m, track 0.4 m) and a passive caster ball.
     The floor's friction is set by the tutorial; obstacles are added to the worldbody. -->
<mujoco model="diffbot">
  <option timestep="0.002" integrator="implicitfast"/>
  <default>
    <geom condim="3" friction="1 0.005 0.0001"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="15 10 0.1" pos="10 5 0" friction="1 0.005 0.0001"/>
    <body name="base" pos="1 5 0.1">
      <freejoint name="base"/>
      <geom name="chassis" type="box" size="0.2 0.14 0.05" pos="0 0 0.04" mass="1.6" rgba="0.2 0.4 0.8 1"/>
      <geom name="caster" type="sphere" size="0.05" pos="-0.15 0 -0.05" mass="0.05" friction="0.001 0.0001 0.0001" condim="1"/>
      <body name="left_wheel" pos="0 0.2 0">
        <joint name="left" type="hinge" axis="0 1 0" damping="0.001"/>
        <geom name="left_tyre" type="cylinder" size="0.1 0.02" euler="90 0 0" mass="0.175" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="right_wheel" pos="0 -0.2 0">
        <joint name="right" type="hinge" axis="0 1 0" damping="0.001"/>
        <geom name="right_tyre" type="cylinder" size="0.1 0.02" euler="90 0 0" mass="0.175" rgba="0.1 0.1 0.1 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="left" joint="left" kv="2.0" ctrlrange="-25 25"/>
    <velocity name="right" joint="right" kv="2.0" ctrlrange="-25 25"/>
  </actuator>
</mujoco>

<mujoco model="one link">
  <option gravity="0 0 0"/>
  <worldbody>
    <body name="link1">
      <joint name="shoulder" type="hinge" axis="0 0 1"/>
      <inertial pos="0.15 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <site name="o1" pos="0.1 0.02 0"/>
      <site name="o2" pos="0.1 -0.02 0"/>
    </body>
    <site name="b1" pos="-0.05 0.02 0"/>
    <site name="b2" pos="-0.05 -0.02 0"/>
  </worldbody>
  <tendon>
    <spatial name="flexor"><site site="b1"/><site site="o1"/></spatial>
    <spatial name="extensor"><site site="b2"/><site site="o2"/></spatial>
  </tendon>
  <actuator>
    <general tendon="flexor" gear="-1"/>
    <general tendon="extensor" gear="-1"/>
  </actuator>
</mujoco>

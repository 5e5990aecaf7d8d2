<!-- The humanoid alone on a floor: the scene of ContactAudit("basic"). -->
<mujoco model="scene_basic">
  <include file="humanoid.xml"/>
  <include file="floor.xml"/>
</mujoco>

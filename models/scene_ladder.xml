<!-- The humanoid, a floor and the ladder (models/ladder.xml): the scene of
     ContactAudit("ladder"). The ladder stands vertically in front of the character, rungs
     along y at x = 0.40 m, climbed facing +x. Poses of the "ladder" library go straight in. -->
<mujoco model="scene_ladder">
  <include file="humanoid.xml"/>
  <include file="floor.xml"/>
  <include file="ladder.xml"/>
</mujoco>

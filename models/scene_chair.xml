<!-- The humanoid, a floor and the chair (models/chair.xml): the scene of
     ContactAudit("chair"). Chair seat centred at x = y = 0, top at z = 0.45 m; the sitter
     faces +x (backrest on the -x side). Poses of the "chair" library go straight in. -->
<mujoco model="scene_chair">
  <include file="humanoid.xml"/>
  <include file="floor.xml"/>
  <include file="chair.xml"/>
</mujoco>

<!-- MyoHand, the musculoskeletal model of the human hand and forearm (myosuite 3.0.0, Apache-2.0), for its
     kinematics: a scene that includes the model's own files from the installed wheel
     (pip install with no dependencies: pip install myosuite==3.0.0 plus the no-deps flag). Its meshes are not in the wheel: hand_design leaves them out
     and draws stand-ins. -->
<mujoco model="MyoHand">
  <include file="myosuite:envs/myo/assets/hand/assets/myohand_assets.xml"/>
  <worldbody>
    <include file="myosuite:envs/myo/assets/hand/assets/myohand_body.xml"/>
  </worldbody>
</mujoco>

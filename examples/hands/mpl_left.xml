<!-- The Modular Prosthetic Limb's left hand (myosuite 3.0.0, MPL_sim, Apache-2.0), from the installed wheel
     (pip install with no dependencies: pip install myosuite==3.0.0 plus the no-deps flag). Its files write the joint ranges in radians and leave the angle
     unit to the scene that includes them, as myosuite's own scenes do: angle="radian". Its couplings (PIP =
     MCP, DIP = 1.1418 MCP, ring ABD = 0.5 pinky ABD) come from the file's equality constraints. -->
<mujoco model="MPL left hand">
  <compiler angle="radian"/>
  <include file="myosuite:envs/myo/assets/MPL_sim/assets/handL_assets.xml"/>
  <worldbody>
    <include file="myosuite:envs/myo/assets/MPL_sim/assets/handL_chain.xml"/>
  </worldbody>
</mujoco>

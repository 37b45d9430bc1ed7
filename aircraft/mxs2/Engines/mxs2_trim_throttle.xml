<?xml version='1.0' encoding='UTF-8'?>
<electric_engine name="mxs2_trim_throttle">
  <!-- No power, no thrust: the throttle for JSBSim's trim; the thrust is the external force of the aircraft file. -->
  <power unit="WATTS">0</power>
</electric_engine>

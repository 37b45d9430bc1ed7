<?xml version='1.0' encoding='UTF-8'?>
<direct name="mxs2_direct">
  <!-- Thrust = the engine's output: 0. -->
</direct>

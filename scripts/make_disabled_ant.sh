#!/usr/bin/env bash
# Writes configs/models/ant_disabled.xml: Gymnasium 1.4.0's ant.xml (as the build bundles it) with the
# two front legs (the model's `front_left_leg` and `front_right_leg`) disabled as in AIRL's transfer
# experiment (Fu et al. 2018): their lower segments (`left_ankle_geom`, `right_ankle_geom`) shortened
# from 0.4 to 0.1 along each axis, so that they no longer reach the floor. Joints, actuators and bodies
# are unchanged, so observations and actions keep Ant-v5's sizes (a reward learned on Ant-v5 reads
# them). plugins/aeirl-mujoco/tests/tasks.rs checks the file against this edit of the bundled model.
set -euo pipefail
cd "$(dirname "$0")/.."
src=$(ls target/*/build/aeirl-mujoco-*/out/assets/ant.xml | head -1)
{
  echo '<!-- Ant-v5 with its two front legs disabled (AIRL'"'"'s transfer task): Gymnasium 1.4.0'"'"'s ant.xml with'
  echo '     left_ankle_geom and right_ankle_geom shortened from 0.4 to 0.1; made by scripts/make_disabled_ant.sh. -->'
  sed -e 's|fromto="0.0 0.0 0.0 0.4 0.4 0.0" name="left_ankle_geom"|fromto="0.0 0.0 0.0 0.1 0.1 0.0" name="left_ankle_geom"|' \
      -e 's|fromto="0.0 0.0 0.0 -0.4 0.4 0.0" name="right_ankle_geom"|fromto="0.0 0.0 0.0 -0.1 0.1 0.0" name="right_ankle_geom"|' "$src"
} > configs/models/ant_disabled.xml
grep -c -E 'fromto="0.0 0.0 0.0 -?0.1 0.1 0.0" name="(left|right)_ankle_geom"' configs/models/ant_disabled.xml

#!/bin/sh
# The study in docs/study/README.md, made with `bmo3d sweep` and `bmo3d report`.
# Run from the repository root:  PYTHONPATH=. sh docs/study/run_study.sh   (about 6 min on a quiet 2-core
# machine; about 30 min on a shared one at load 5-13)
# Extra arguments go to every sweep (e.g. --resume after an interruption). S and P pick the folders.
# Run it on a frozen checkout (git archive HEAD | tar -x -C /tmp/snap): in a shared working tree
# the simulator may change during the sweeps (the code column of the tables shows it).
set -e
PY=${PY:-python}
S=${S:-docs/study/sweeps}
P=${P:-docs/study/png}
W=${WORKERS:-2}
T=${T:-$(mktemp -d)}  # every plot of every report

# 1. Step size vs convergence time and accuracy, single lamp (paper: 5, 10, 20 cm)
$PY -m bmo3d sweep bflybot_one_lamp --grid bmo.step_size=0.05,0.10,0.20 --seeds 5 --workers $W --out $S/step_size "$@"
# 2. Initial placement vs convergence: quadrants or random, far from (margin 0.1 m) or near (0.45 m) the lamp
$PY -m bmo3d sweep bflybot_one_lamp --grid vehicles.placement=quadrants,random --grid vehicles.margin=0.1,0.45 --seeds 3 --workers $W --out $S/placement "$@"
# 3. Bots per lamp with two lamps, at two step sizes (the paper: placement and step size matter)
$PY -m bmo3d sweep bflybot_two_lamps --grid bmo.step_size=0.10,0.20 --seeds 3 --workers $W --out $S/two_lamps "$@"
# 4. Moving lamps: linear, circle, up-down
for m in bflybot_lamps_linear bflybot_lamp_circle bflybot_lamps_updown; do
  $PY -m bmo3d sweep $m --seeds 3 --workers $W --out $S/$m "$@"
done
# 5. BMO vs GSO on benchmark functions: peaks captured vs number of agents
$PY -m bmo3d sweep optimize:three-peaks --grid algorithm=bmo,gso --grid agents=10,25,50,100 --seeds 5 --workers $W --reuse-workers --out $S/bmo_gso_three_peaks "$@"
$PY -m bmo3d sweep optimize:rastrigin --grid algorithm=bmo,gso --grid agents=25,50,100,200 --seeds 5 --workers $W --reuse-workers --out $S/bmo_gso_rastrigin "$@"

for d in step_size placement two_lamps bflybot_lamps_linear bflybot_lamp_circle bflybot_lamps_updown bmo_gso_three_peaks bmo_gso_rastrigin; do
  $PY -m bmo3d report $S/$d --png-dir $T/$d --out $T/$d.html
done
# The plots the README shows, as $P/<sweep>--<metric>.png (every plot stays in $T/<sweep>/)
mkdir -p $P
for f in step_size/sweep.converged_s step_size/sweep.robot_distance_m.mean_second_half \
         step_size/sources.0.robots_within placement/sweep.converged_s \
         two_lamps/sources.0.robots_within two_lamps/sources.1.robots_within \
         bflybot_lamps_linear/tracking_error_m.mean_second_half bflybot_lamp_circle/tracking_error_m.mean_second_half \
         bflybot_lamps_updown/tracking_error_m.mean_second_half \
         bmo_gso_three_peaks/peaks_captured bmo_gso_three_peaks/mean_distance_to_peak \
         bmo_gso_rastrigin/peaks_captured bmo_gso_rastrigin/mean_distance_to_peak; do
  cp "$T/$f.png" "$P/$(dirname $f)--$(basename $f).png"
done

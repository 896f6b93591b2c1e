#!/usr/bin/env bash
# Regenerates every file under docs/figures/ that the manual (docs/guide/, docs/theory/) shows.
#   docs/make-figures.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -q
T=target/release/tune
out=docs/figures
rm -rf "$out"
mkdir -p "$out/example" "$out/paper" "$out/quad"

# Worked example: the paper-loop C_H design on the reference pitch model, drawn; and the lbw
# design in PX4's loop, exported for PX4.
$T --arch cascade --req hbw data/pitch.toml -o "$out/example/c_h.toml" --plot "$out/example"
$T --arch cascade --req lbw --autopilot px4@1.15 data/pitch.toml -o "$out/example/c_l.toml" \
   --emit px4 "$out/example/c_l.params" --emit px4-shell "$out/example/c_l.sh"

# The paper's Figs 8-10: the published gains of Tables 3 and 4 on one figure each.
$T analyze --arch cascade --req lbw --gains kp=0.187,ki=0.362,kd=0.00344,kr=3.30 data/pitch.toml -o "$out/paper/C_L.toml" || true
$T analyze --arch cascade --req lbw --gains kp=0.0646,ki=0.107,kd=0,kr=3.10 data/pitch.toml -o "$out/paper/C_L_D0.toml" || true
$T analyze --arch pi --req lbw --gains kr=0.264,kw=0.0757,ki=0.3,kwi=0.0390 data/pitch.toml -o "$out/paper/G_L.toml" || true
$T analyze --arch cascade --req hbw --gains kp=0.142,ki=0.287,kd=0.00263,kr=12.5 data/pitch.toml -o "$out/paper/C_H.toml" || true
$T analyze --req lbw --compare "$out/paper/C_L.toml" "$out/paper/C_L_D0.toml" "$out/paper/G_L.toml" "$out/paper/C_H.toml" \
   data/pitch.toml --plot "$out/paper" > "$out/paper/report.txt" || true

# Three axes (illustrative roll and yaw models), one gains file.
$T --arch cascade --req hbw --req-yaw lbw --roll data/roll.toml --pitch data/pitch.toml --yaw data/yaw.toml \
   -o "$out/quad/quad.toml"
# Identification from the simulated flight (tests/it/common/flight.rs): Figs 6 and 7.
mkdir -p "$out/identify"
cargo run --release -q --example write_flight_logs -- "$PWD/target/flight.ulg" > /dev/null
$T identify target/flight.ulg --axis pitch --from 4 --to 96 --plot "$out/identify" > "$out/identify/report.txt"
# Nonlinear validation on SO(3): the paper's large doublet with C_H, and G_L's sweep.
mkdir -p "$out/sim"
$T simulate --gains "$out/example/c_h.toml" data/pitch.toml --scenario doublet --amplitude-deg 30 \
   --plot "$out/sim/c_h_doublet.svg" > "$out/sim/c_h_doublet.txt"
$T simulate --gains "$out/paper/G_L.toml" data/pitch.toml --scenario sweep --amplitude-deg 10 \
   --plot "$out/sim/g_l_sweep.svg" > "$out/sim/g_l_sweep.txt"
$T simulate --gains "$out/paper/C_H.toml" data/pitch.toml --scenario rotation --rotation-axis 1,1,1 --angle-deg 179 \
   --duration 4 --plot "$out/sim/c_h_rotation.svg" > "$out/sim/c_h_rotation.txt"
# The bandwidth trade-off: both laws over a grid of requirements (issue 5).
mkdir -p "$out/sweep"
$T sweep --arch cascade,pi data/pitch.toml --grid drb=1:12:0.5 --grid hf_db=3,6 \
   -o "$out/sweep/tradeoff.csv" --plot "$out/sweep" 2> "$out/sweep/summary.txt"
# Robust tuning (issue 7): the nominal C_L and the robust design on the uncertain family.
mkdir -p "$out/robust"
$T --arch cascade --req lbw data/pitch.toml -o "$out/robust/c_l.toml"
$T --robust --arch cascade --req lbw data/pitch-uncertain.toml -o "$out/robust/c_l_rob.toml" --plot "$out/robust"
$T analyze --robust --req lbw --compare "$out/robust/c_l.toml" "$out/robust/c_l_rob.toml" data/pitch-uncertain.toml \
   > "$out/robust/report.txt" || true
# Tuning from a measured frequency response (issue 7): the noisy example data.
mkdir -p "$out/frd"
$T --arch cascade --req hbw data/pitch-frd-noisy.toml -o "$out/frd/c_h_frd.toml" --plot "$out/frd"
echo "figures in $out"

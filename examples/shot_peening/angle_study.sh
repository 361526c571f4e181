#!/bin/sh
# angle_study.sh: v_imp / v_i by angle of attack. Runs shot_peening once per angle (same scene
# otherwise) into OUT/angle_DEG/ and plots, with gnuplot, the v_imp / v_i histograms of all
# angles in one figure (OUT/speed_by_angle.png) and the mean v_imp / v_i and mean normal
# v_imp / v_i against the angle (OUT/mean_speed_by_angle.png).
#
#   angle_study.sh SHOT_PEENING OUT [SHOTS [ANGLE...]]    (defaults: 2000 shots; 30 45 60 90)
#
# Extra shot_peening flags go in the environment variable SHOT_PEENING_FLAGS.
set -eu
if [ $# -lt 2 ]; then
  echo "usage: $0 SHOT_PEENING OUT [SHOTS [ANGLE...]]" >&2
  exit 2
fi
program=$1
out=$2
shots=${3:-2000}
[ $# -ge 3 ] && shift 3 || shift $#
angles=${*:-30 45 60 90}
mkdir -p "$out"
velocity=$("$program" --shots 1 --json ${SHOT_PEENING_FLAGS:-} | sed 's/.*"velocity":\([0-9.e+-]*\).*/\1/')

summary="$out/mean_speed_by_angle.csv"
echo "angle_deg,mean_ratio,mean_normal_ratio,impacts" > "$summary"
plot=""
for angle in $angles; do
  echo "angle_study: angle $angle deg, $shots shots ..." >&2
  # shellcheck disable=SC2086
  json=$("$program" --angle "$angle" --shots "$shots" --out "$out/angle_$angle" --json ${SHOT_PEENING_FLAGS:-})
  mean=$(echo "$json" | sed 's/.*"mean_impact_velocity_m_s":\([0-9.e+-]*\).*/\1/')
  normal=$(echo "$json" | sed 's/.*"mean_normal_impact_velocity_m_s":\([0-9.e+-]*\).*/\1/')
  impacts=$(echo "$json" | sed 's/.*"shot_target_collisions":\([0-9]*\).*/\1/')
  echo "$angle,$(awk "BEGIN{print $mean/$velocity}"),$(awk "BEGIN{print $normal/$velocity}"),$impacts" >> "$summary"
  # v_imp / v_i from impacts.csv (column 9, impact_speed_m_s) in bins of 0.05 centred on 0,
  # 0.05, ..., 1.2 (v_i mid-bin), as a density.
  awk -F, -v v="$velocity" 'NR > 1 { b = int($9 / v / 0.05 + 0.5); if (b > 24) b = 24; n[b]++; t++ }
    END { print "ratio,density"; for (b = 0; b < 25; b++) printf "%g,%g\n", b * 0.05, n[b] / (t * 0.05) }' \
    "$out/angle_$angle/impacts.csv" > "$out/angle_$angle/speed_histogram.csv"
  plot="$plot${plot:+, }'angle_$angle/speed_histogram.csv' using 1:2 skip 1 with linespoints lw 2 title '$angle deg'"
done

if ! command -v gnuplot >/dev/null 2>&1; then
  echo "angle_study: gnuplot not found: data in $out, no plots" >&2
  exit 0
fi
cd "$out"
gnuplot <<GP
set terminal pngcairo size 800,560 noenhanced font 'Sans,10'
set datafile separator ','
set output 'speed_by_angle.png'
set title 'v_imp / v_i by angle of attack ($shots shots each)'
set xlabel 'v_imp / v_i'
set ylabel 'probability density'
set xrange [-0.025:1.225]
set key top left
plot $plot
set output 'mean_speed_by_angle.png'
set title 'mean impact speed by angle of attack ($shots shots each)'
set xlabel 'angle of attack (deg)'
set ylabel 'mean / v_i'
set xrange [0:95]
set yrange [0:1.05]
set key bottom left
plot 'mean_speed_by_angle.csv' using 1:2 skip 1 with linespoints lw 2 pt 7 title 'v_imp / v_i', \
     '' using 1:3 skip 1 with linespoints lw 2 pt 5 title 'normal v_imp / v_i'
GP
echo "angle_study: wrote $out/speed_by_angle.png and $out/mean_speed_by_angle.png" >&2

#!/usr/bin/env bash
# run.sh: times LIGGGHTS 3.8 on in.peening (one core), optionally alternating with peendem.
#
#   ./run.sh            # 90 and 45 deg x plane and STL wall, REPEATS timed runs each + 1 count run
#   ./run.sh skin       # neighbour-skin study: 90 deg, plane, SKINS
#
# Environment (all optional):
#   REPEATS=5             timed runs per configuration (median reported)
#   ANGLES="90 45"        angles of attack (deg)
#   WALLS="plane mesh"    plane = primitive zplane 0, mesh = target_square.stl
#   SHOTS=10000           shots per run
#   SKIN=0.001            neighbour skin (m) of the timed runs
#   SKINS="0.0003 0.0006 0.001 0.002"   skins of the skin study
#   COUNT=1               1 = one extra run per configuration that dumps contacts every
#                         COUNT_N=4 steps and counts collisions (not timed with the others:
#                         the dumps cost LIGGGHTS time, see RESULTS.md)
#   LIGGGHTS=liggghts     the executable
#   LIGGGHTS_VARS=""      extra "-var NAME VALUE" pairs for every LIGGGHTS run
#   WORKDIR=/tmp/peendem-liggghts.XXXX   where screen files and dumps go (kept)
#   PEENDEM_CMD=""        a shell command timing peendem on the same scene; when set, it runs
#                         after every LIGGGHTS run (A B A B ...), with ANGLE, WALL (plane|mesh),
#                         SHOTS and SKIN exported, and its median wall time and the ratio
#                         LIGGGHTS / peendem are printed. Its stdout is kept in WORKDIR; lines
#                         "shot_target_collisions N" and "shot_shot_collisions N" in it (or the
#                         JSON keys of shot_peening --json) are shown beside LIGGGHTS' counts.
# Times are of the whole process (start-up included: about 0.5 s of wall time for LIGGGHTS,
# mostly Open MPI's singleton start, 0.2 s of cpu): wall and cpu (user + sys), see timed().
# "Loop time" is LIGGGHTS' own timer summed over the run segments (the time stepping only).
# The load average (uptime) is printed with each run: the machine is shared.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
mode="${1:-scene}"
REPEATS="${REPEATS:-5}"
ANGLES="${ANGLES:-90 45}"
WALLS="${WALLS:-plane mesh}"
SHOTS="${SHOTS:-10000}"
SKIN="${SKIN:-0.001}"
SKINS="${SKINS:-0.0003 0.0006 0.001 0.002}"
COUNT="${COUNT:-1}"
COUNT_N="${COUNT_N:-4}"
LIGGGHTS="${LIGGGHTS:-liggghts}"
LIGGGHTS_VARS="${LIGGGHTS_VARS:-}"
PEENDEM_CMD="${PEENDEM_CMD:-}"
THERMO_N=100
export OMP_NUM_THREADS=1
WORKDIR="${WORKDIR:-$(mktemp -d /tmp/peendem-liggghts.XXXX)}"
mkdir -p "$WORKDIR"

[[ -f "$here/nozzle_disc.stl" && -f "$here/target_square.stl" ]] || python3 "$here/make_meshes.py"

load() { uptime | sed 's/.*load average: //'; }
median() { python3 -c 'import statistics,sys; print(f"{statistics.median(float(x) for x in sys.argv[1:]):.4f}")' "$@"; }
spread() { python3 -c 'import sys; v=[float(x) for x in sys.argv[1:]]; print(f"{min(v):.2f}-{max(v):.2f}")' "$@"; }
key() { awk -v k="$1" '$1 == k { print $2 }' "$2"; }

# Runs "$@" and prints "wall_s cpu_s" (cpu = user + sys of the process and its children, the
# figure that a shared, oversubscribed machine disturbs least), both to the millisecond, from
# getrusage: /usr/bin/time prints cpu to 10 ms, which moved a 0.25 s run's ratio by 4 %.
# Its stdout goes to $out.
timed() {
  local out="$1"; shift
  python3 -c '
import resource, subprocess, sys, time
def cpu():  # of the children waited for (python may start some of its own first)
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    return used.ru_utime + used.ru_stime
cpu_before, start = cpu(), time.perf_counter()
with open(sys.argv[1], "wb") as out:
    code = subprocess.call(sys.argv[2:], stdout=out)
wall = time.perf_counter() - start
print(f"{wall:.4f} {cpu() - cpu_before:.4f}")
sys.exit(code)' "$out" "$@"
}

# One LIGGGHTS run: screen file $1, then -var pairs; prints "wall_s cpu_s".
run_liggghts() {
  local screen="$1" r; shift
  # shellcheck disable=SC2086
  r=$(cd "$WORKDIR" && timed /dev/null "$LIGGGHTS" -in "$here/in.peening" -log none \
      -screen "$screen" -var meshdir "$here" -var shots "$SHOTS" -var thermo_n "$THERMO_N" \
      "$@" $LIGGGHTS_VARS)
  grep -q '^DONE' "$screen" || { echo "LIGGGHTS run failed, see $screen" >&2; exit 1; }
  echo "$r"
}

run_peendem() { timed "$1" bash -c "$PEENDEM_CMD"; }

peendem_count() {  # $1 = file, $2 = name
  grep -oE "\"?$2\"?[ :]+[0-9]+" "$1" | tail -1 | grep -oE '[0-9]+$' || echo "-"
}

version=$(cd "$WORKDIR" && "$LIGGGHTS" -log none -h 2>/dev/null | grep -m1 -o 'LIGGGHTS-PUBLIC [0-9.]*' || true)
echo "# machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc --all) cores; ${version:-$LIGGGHTS}"
echo "# workdir: $WORKDIR; shots $SHOTS; repeats $REPEATS; skin $SKIN; PEENDEM_CMD ${PEENDEM_CMD:-(unset)}"

# One configuration: timed repeats (alternating with peendem if asked), then the count run.
configuration() {  # angle wall skin label
  local angle="$1" wall="$2" skin="$3" label="$4" mesh=0 tag walls=() cpus=() pwalls=() pcpus=() r
  [[ "$wall" == mesh ]] && mesh=1
  tag="a${angle}_${wall}_s${skin}"
  export ANGLE="$angle" WALL="$wall" SHOTS SKIN="$skin"
  for ((r = 1; r <= REPEATS; r++)); do
    local l w
    l="$(load)"
    w=$(run_liggghts "$WORKDIR/$tag.r$r.screen" -var angle "$angle" -var wall_mesh "$mesh" -var skin "$skin")
    walls+=("${w% *}"); cpus+=("${w#* }")
    echo "#   $label run $r: LIGGGHTS wall ${w% *} s, cpu ${w#* } s (load before: $l)"
    if [[ -n "$PEENDEM_CMD" ]]; then
      l="$(load)"
      w=$(run_peendem "$WORKDIR/$tag.r$r.peendem")
      pwalls+=("${w% *}"); pcpus+=("${w#* }")
      echo "#   $label run $r: peendem  wall ${w% *} s, cpu ${w#* } s (load before: $l)"
    fi
  done
  python3 "$here/parse_run.py" "$WORKDIR/$tag.r1.screen" "$THERMO_N" >"$WORKDIR/$tag.stats"
  local loops=() f
  for f in "$WORKDIR/$tag".r*.screen; do
    loops+=("$(python3 "$here/parse_run.py" "$f" "$THERMO_N" | awk '$1=="loop_time_s"{print $2}')")
  done
  local med cmed pstep inflight mps st="-" ss="-" cw="-"
  med=$(median "${walls[@]}")
  cmed=$(median "${cpus[@]}")
  pstep=$(key particle_steps "$WORKDIR/$tag.stats")
  inflight=$(key mean_in_flight "$WORKDIR/$tag.stats")
  mps=$(python3 -c "print(f'{$pstep / $cmed:.3g}')")
  if [[ "$COUNT" == 1 ]]; then
    mkdir -p "$WORKDIR/$tag.count"
    cw=$(run_liggghts "$WORKDIR/$tag.count/screen" -var angle "$angle" -var wall_mesh "$mesh" \
         -var skin "$skin" -var count 1 -var count_n "$COUNT_N" -var outdir "$WORKDIR/$tag.count")
    cw="${cw#* }"
    python3 "$here/count_collisions.py" "$WORKDIR/$tag.count" >"$WORKDIR/$tag.count/counts"
    st=$(key shot_target_collisions "$WORKDIR/$tag.count/counts")
    ss=$(key shot_shot_collisions "$WORKDIR/$tag.count/counts")
    rm -f "$WORKDIR/$tag.count/"*.dump
  fi
  local row
  row="| $label | $med ($(spread "${walls[@]}")) | $cmed ($(spread "${cpus[@]}")) | $(median "${loops[@]}") | $pstep | $mps | $inflight | $st | $ss | $cw"
  if [[ -n "$PEENDEM_CMD" ]]; then
    local pmed pcmed
    pmed=$(median "${pwalls[@]}")
    pcmed=$(median "${pcpus[@]}")
    row+=" | $pmed | $pcmed | $(python3 -c "print(f'{$med / $pmed:.2f} / {$cmed / $pcmed:.2f}')") | $(peendem_count "$WORKDIR/$tag.r1.peendem" shot_target_collisions) | $(peendem_count "$WORKDIR/$tag.r1.peendem" shot_shot_collisions)"
  fi
  rows+=("$row |")
}

rows=()
if [[ "$mode" == skin ]]; then
  for s in $SKINS; do configuration 90 plane "$s" "90 deg, plane, skin $s m"; done
else
  for a in $ANGLES; do for w in $WALLS; do configuration "$a" "$w" "$SKIN" "$a deg, $w"; done; done
fi

head="| scene | LIGGGHTS wall s, median (range) | cpu s, median (range) | Loop time s | particle-steps | particle-steps per cpu s | mean shots in flight | shot-target | shot-shot | count-run cpu s"
sep="|---|---|---|---|---|---|---|---|---|---"
if [[ -n "$PEENDEM_CMD" ]]; then
  head+=" | peendem wall s | peendem cpu s | LIGGGHTS/peendem wall / cpu | peendem shot-target | peendem shot-shot"
  sep+="|---|---|---|---|---"
fi
echo "$head |"
echo "$sep|"
printf '%s\n' "${rows[@]}"

# peen_optimise on a cheap problem, then peen_optimise_check on its history.csv (bounds, better
# than the start, best point against the closed form $ENV{EXPECT} +- $ENV{TOLERANCE}).
file(REMOVE_RECURSE ${OUT})
execute_process(COMMAND ${OPTIMISE} ${TOML} --out ${OUT} RESULT_VARIABLE rc OUTPUT_VARIABLE out)
message("${out}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "peen_optimise failed: ${rc}")
endif()
execute_process(COMMAND ${CHECK} ${OUT}/history.csv angle 30 90 $ENV{EXPECT} $ENV{TOLERANCE} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "peen_optimise_check failed")
endif()

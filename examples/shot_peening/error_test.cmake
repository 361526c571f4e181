# Runs PROGRAM with ARGS (a ;-list) and requires exit code RC and stderr matching MESSAGE.
execute_process(COMMAND ${PROGRAM} ${ARGS} RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_QUIET)
message("${err}")
if(NOT rc EQUAL RC)
  message(FATAL_ERROR "exit code ${rc}, expected ${RC}")
endif()
if(NOT err MATCHES "${MESSAGE}")
  message(FATAL_ERROR "stderr does not match: ${MESSAGE}")
endif()

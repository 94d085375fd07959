#!/bin/sh
# The step of lab/lava/rig-acceptance.yaml: runs the rig with LAVA output, so the dispatcher
# records every criterion as a test case, then turns the rig's exit code into LAVA's terms:
#   0, 1   the results are the test cases (1: some criterion failed: a test failure, not an error)
#   3      infrastructure (board or link not answering, port busy, emulator failed): lava-test-raise,
#          so the job ends Incomplete instead of reporting a board failure
#   2      bad input (scenario, option, configuration): lava-test-raise too
#   129/130/143  interrupted: lava-test-raise
# Environment: RIG, SCENARIOS, PORT, DUT, STATION, OPERATOR, DB, JUNIT (empty: not passed).
set -u
set -- run "${SCENARIOS:-scenarios/acceptance}" --format lava
[ -n "${PORT:-}" ] && set -- "$@" --port "$PORT"
[ -n "${DUT:-}" ] && set -- "$@" --dut "$DUT"
[ -n "${STATION:-}" ] && set -- "$@" --station "$STATION"
[ -n "${OPERATOR:-}" ] && set -- "$@" --operator "$OPERATOR"
[ -n "${DB:-}" ] && set -- "$@" --db "$DB"
[ -n "${JUNIT:-}" ] && set -- "$@" --junit "$JUNIT"
${RIG:-rig} "$@"   # RIG unquoted: it may carry options, e.g. "rig --log-level info"
rc=$?
case $rc in
  0|1) exit 0 ;;
  2) lava-test-raise "rig: bad input or usage (exit 2): see the log above" ;;
  3) lava-test-raise "rig: infrastructure error (exit 3): board, link, emulator or database did not work" ;;
  *) lava-test-raise "rig: exit $rc (interrupted or unexpected)" ;;
esac
exit "$rc"

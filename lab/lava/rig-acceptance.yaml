# Lava-Test Test Definition 1.0: the rig's acceptance set on a LAVA dispatcher host whose board
# (or a ser2net export of it) the rig reaches. Each criterion becomes a LAVA test case with its
# result, measurement and units; a test set per scenario. lab/lava/README.md has a job example.
metadata:
  format: Lava-Test Test Definition 1.0
  name: rig-acceptance
  description: "gyro-drift HIL rig: the acceptance scenarios against one board, every criterion a test case"
  maintainer:
    - rig@example.invalid
  os:
    - debian
  scope:
    - functional
  devices:
    - tms320vc33-gyro

# Overridden by the job's `parameters:`. RIG is the rig executable on the dispatcher host;
# SCENARIOS a scenario file, folder or suite of this repository; PORT a port string or a
# [ports] name of the host's rig.toml (empty: the host's RIG_PORT / rig.toml port); DUT the
# board's serial number; DB empty: the host's RIG_DB / rig.toml database.
params:
  RIG: "rig"
  SCENARIOS: "scenarios/acceptance"
  PORT: ""
  DUT: ""
  STATION: ""
  OPERATOR: "lava"
  DB: ""
  JUNIT: "rig-acceptance.xml"

run:
  steps:
    - RIG="$RIG" SCENARIOS="$SCENARIOS" PORT="$PORT" DUT="$DUT" STATION="$STATION" OPERATOR="$OPERATOR" DB="$DB" JUNIT="$JUNIT" ./lab/lava/run-acceptance.sh

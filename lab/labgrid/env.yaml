# labgrid environment for one bench: the place "gyro-bench-3", a TMS320VC33 board (or vc33-emu)
# whose UART the lab host exports with ser2net (ser2net.yaml beside this file). The rig reaches
# it at rfc2217://HOST:PORT?baud=SPEED; see README.md.
#
#   pytest --lg-env lab/labgrid/env.yaml lab/labgrid/test_rig_place.py
#
# host/port/speed/protocol are the bench's; the CTest (tests/lab/run_labgrid_example.py) runs
# this very file with them replaced by a live ser2net + emulator on 127.0.0.1.
targets:
  main:
    resources:
      NetworkSerialPort:
        host: lab-host-3.example.org   # the machine running ser2net
        port: 3001                     # its telnet(rfc2217) accepter for this board
        speed: 115200                  # the board's UART rate: sent as SET-BAUDRATE
        protocol: rfc2217              # or "raw" for a plain tcp accepter (the rig uses tcp://)

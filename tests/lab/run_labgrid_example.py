#!/usr/bin/python3
"""CTest driver of the labgrid example (lab/labgrid/): a real export, labgrid's pytest plugin,
the real rig.

1. lab_export starts the emulator (paced at 2 Mbaud) and Debian's ser2net with the example's own
   ser2net.yaml, pointed at the emulator's pty and at 127.0.0.1 on a free port.
2. The example's env.yaml is copied with its NetworkSerialPort's host/port/speed set to that
   export (everything else as written).
3. pytest (Debian's, with labgrid's plugin: --lg-env) runs lab/labgrid/test_rig_place.py, which
   resolves the port through labgrid and runs `rig run --port rfc2217://...`.

Exit: pytest's code; 77 (CTest SKIP_RETURN_CODE) only when labgrid, pytest or PyYAML is not
installed; 1 when the export does not come up. The export is stopped whatever happens: its
stdin is closed (it stops at EOF), and it dies with this script (PR_SET_PDEATHSIG).
"""
import argparse
import ctypes
import json
import os
import pathlib
import signal
import subprocess
import sys
import tempfile

SKIP = 77
BAUD = 2_000_000  # the paper scenario in a few seconds (115200 would take ~40 s)


def die_with_parent():
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lab-export", required=True)
    ap.add_argument("--emulator", required=True)
    ap.add_argument("--rig", required=True)
    ap.add_argument("--example", required=True, type=pathlib.Path)
    args = ap.parse_args()
    try:
        import labgrid  # noqa: F401  (the plugin pytest loads)
        import pytest  # noqa: F401
        import yaml
    except ImportError as e:
        print(f"SKIPPED: the labgrid example needs Debian's labgrid and python3-pytest ({e}); "
              "scripts/setup.sh installs them")
        return SKIP

    with tempfile.TemporaryDirectory(prefix="rig-labgrid-") as tmp:
        tmp = pathlib.Path(tmp)
        (tmp / "export").mkdir()
        exporter = subprocess.Popen(
            [args.lab_export, "--emulator", args.emulator, "--baud", str(BAUD), "--dir", str(tmp / "export"),
             "--ser2net-config", str(args.example / "ser2net.yaml")],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, preexec_fn=die_with_parent)
        try:
            line = exporter.stdout.readline()
            if not line:
                print(f"lab_export did not come up (exit {exporter.wait(timeout=10)})", file=sys.stderr)
                return 1
            exported = json.loads(line)
            print(f"export: {exported}")
            env = yaml.safe_load((args.example / "env.yaml").read_text())
            port = env["targets"]["main"]["resources"]["NetworkSerialPort"]
            assert port["protocol"] == exported["protocol"], "env.yaml and ser2net.yaml disagree on the protocol"
            port.update(host=exported["host"], port=exported["port"], speed=exported["speed"])
            (tmp / "env.yaml").write_text(yaml.safe_dump(env))
            cmd = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-v", f"--lg-env={tmp / 'env.yaml'}",
                   f"--rig={args.rig}", f"--rootdir={args.example}", str(args.example / "test_rig_place.py")]
            print(" ".join(cmd), flush=True)
            env_vars = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")  # no __pycache__ in the source tree
            return subprocess.run(cmd, cwd=tmp, env=env_vars, timeout=240).returncode
        finally:
            exporter.stdin.close()  # lab_export stops at EOF
            try:
                exporter.wait(timeout=15)
            except subprocess.TimeoutExpired:
                exporter.kill()
                exporter.wait()


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""`rig run --format lava` read by lava-dispatcher's own code (issue #13 item 4).

Takes the pattern and the parsing code from Debian's lava-dispatcher package at test time
(`apt-get download lava-dispatcher` + `dpkg -x` into a cache folder under build/, without
installing its dependencies; nothing of it is committed):

  * the "signal" regular expression of lava_dispatcher/actions/test/shell.py
    (TestShellAction._reset_patterns), compiled with re.M as pexpect does;
  * handle_testcase() of the same file and SignalMatch.match() of lava_dispatcher/connection.py,
    taken out of the files with `ast` and executed as they are (their two exception classes
    stubbed: lava_common is not installed).

Then runs the rig on two small scenarios (one passing, one failing), feeds its stdout through
them as the dispatcher does for TESTSET and TESTCASE signals, and checks that every criterion of
every stored run (`rig runs --json`) is recognised, in its set, with its result, measurement and
unit. Last, the test definition lab/lava/rig-acceptance.yaml is run the way lava-dispatcher runs
one (its params as shell variables, job parameters after them, `set -e`, the steps from the
repository's root, the package's lava_test_shell scripts on PATH): once passing its test cases
through, once against a port that is not there, which must end in a TESTRAISE (an infrastructure
error makes the job Incomplete, never a board failure).
Exit 0 pass, 1 fail, 77 skipped (the package cannot be had here: no apt, no network).
"""
import argparse
import ast
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

SKIP = 77


# The loader asks a noise criterion for a rate bound or a stated waiver (docs/scenarios.md "Rate
# fidelity"); these scenarios test the LAVA signals, not the filter.
WAIVER = 'rate_fidelity_waiver = "a LAVA signal test, not the filter\'s rate fidelity"\n'

def fetch_package(cache):
    """The unpacked lava-dispatcher package under `cache`, downloading it once."""
    root = os.path.join(cache, "root")
    marker = os.path.join(cache, "unpacked")
    if os.path.exists(marker):
        return root
    if not shutil.which("apt-get") or not shutil.which("dpkg"):
        print("SKIPPED: no apt-get/dpkg to fetch Debian's lava-dispatcher")
        sys.exit(SKIP)
    os.makedirs(cache, exist_ok=True)
    for old in os.listdir(cache):
        if old.endswith(".deb"):
            os.remove(os.path.join(cache, old))
    got = subprocess.run(["apt-get", "download", "lava-dispatcher"], cwd=cache, capture_output=True, text=True)
    debs = [f for f in os.listdir(cache) if f.startswith("lava-dispatcher_") and f.endswith(".deb")]
    if got.returncode != 0 or not debs:
        print("SKIPPED: apt-get download lava-dispatcher failed (no package list or no network?):\n"
              + got.stdout + got.stderr)
        sys.exit(SKIP)
    subprocess.run(["dpkg", "-x", os.path.join(cache, debs[0]), root], check=True)
    with open(marker, "w") as f:
        f.write(debs[0] + "\n")
    return root


def dispatcher_code(root):
    """The signal pattern, handle_testcase and SignalMatch, from the package's own files."""
    base = None
    for dirpath, _dirs, files in os.walk(root):
        if dirpath.endswith("lava_dispatcher") and "connection.py" in files:
            base = dirpath
            break
    if base is None:
        raise SystemExit("lava-dispatcher unpacked, but lava_dispatcher/connection.py is not in it")
    shell_py = os.path.join(base, "actions", "test", "shell.py")
    connection_py = os.path.join(base, "connection.py")
    shell_tree = ast.parse(open(shell_py).read(), shell_py)
    connection_tree = ast.parse(open(connection_py).read(), connection_py)

    pattern = None
    for node in ast.walk(shell_tree):
        if isinstance(node, ast.Dict):
            for k, v in zip(node.keys, node.values):
                if isinstance(k, ast.Constant) and k.value == "signal" and isinstance(v, ast.Constant):
                    pattern = v.value
    if pattern is None:
        raise SystemExit(f"no 'signal' pattern in {shell_py}")

    class JobError(Exception):
        pass

    class TestError(Exception):
        pass

    class InternalObject:
        pass

    namespace = {"JobError": JobError, "TestError": TestError, "InternalObject": InternalObject}
    exec("import decimal\n", namespace)
    found = set()
    for tree, name, path in ((shell_tree, "handle_testcase", shell_py), (connection_tree, "SignalMatch", connection_py)):
        for node in tree.body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name == name:
                exec(compile(ast.Module(body=[node], type_ignores=[]), path, "exec"), namespace)
                found.add(name)
    if found != {"handle_testcase", "SignalMatch"}:
        raise SystemExit(f"lava-dispatcher's code changed: found only {found}")
    return re.compile(pattern, re.M), namespace["handle_testcase"], namespace["SignalMatch"](), TestError, JobError


def dispatcher_results(text, signal, handle_testcase, signal_match):
    """What the dispatcher records from `text`: (set, case) -> result dict (its check_patterns)."""
    results = {}
    testset = None
    for m in signal.finditer(text):
        name, params = m.groups()
        params = params.split()
        if name == "TESTSET":
            action = params.pop(0)
            testset = params[0] if action == "START" else None
        elif name == "TESTCASE":
            res = signal_match.match(handle_testcase(params), fixupdict={})
            entry = {"result": res["result"]}
            if "measurement" in res:
                entry["measurement"] = float(res["measurement"])
                if "units" in res:
                    entry["units"] = res["units"]
            results[(testset, res["test_case_id"])] = entry
    return results


def run_definition(definition, source_root, shell_dir, emulator, parameters):
    """Runs a Lava-Test Test Definition's steps as lava-dispatcher's run.sh does; its output."""
    import yaml

    with open(definition) as f:
        testdef = yaml.safe_load(f)
    if testdef["metadata"]["format"] != "Lava-Test Test Definition 1.0":
        raise SystemExit(f"{definition}: metadata.format is {testdef['metadata']['format']!r}")
    lines = ["###default parameters from test definition###\n"]
    for k, v in testdef.get("params", {}).items():
        lines.append("%s='%s'\n" % (k, v if v else ""))
    lines.append("###test parameters from job submission###\n")
    for k, v in parameters.items():
        lines.append("%s='%s'\n" % (k, v if v else ""))
    lines += ["set -e\n", f"cd {source_root}\n"]
    lines += ["%s\n" % step for step in testdef["run"]["steps"] if step is not None]
    env = dict(os.environ, PATH=shell_dir + os.pathsep + os.environ["PATH"], RIG_CONFIG="", RIG_DB="", RIG_PORT="",
               RIG_EMULATOR=emulator)
    done = subprocess.run(["/bin/sh", "-c", "".join(lines)], capture_output=True, text=True, env=env)
    return done.returncode, done.stdout, done.stderr


def scenario(path, name, acceptance):
    with open(path, "w") as f:
        f.write(f'name = "{name}"\n[source]\nkind = "synth"\nmodel = "paper"\nsamples = 4000\nseed = 42\n'
                f'bias = 2.4899\n[filter]\nform = "paper"\nmodel = "fit"\nr_over_q = 100.0\n[acceptance]\n{acceptance}')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rig", required=True)
    ap.add_argument("--emulator", required=True)
    ap.add_argument("--cache", required=True, help="folder for the downloaded package (under build/)")
    ap.add_argument("--source", required=True, help="the repository (lab/lava/rig-acceptance.yaml)")
    args = ap.parse_args()

    root = fetch_package(args.cache)
    signal, handle_testcase, signal_match, TestError, JobError = dispatcher_code(root)
    shell_dir = next(d for d, _s, files in os.walk(root) if "lava-test-raise" in files and "lava-common-functions" in files)

    failures = []
    with tempfile.TemporaryDirectory(prefix="rig-lava-") as tmp:
        scenario(os.path.join(tmp, "lava-pass.toml"), "lava-pass",
                 "variance_reduction_min = 10.0\nmean_shift_max = 5e-5\nreference_deviation_max = 1e-5\n"
                 "board_resets_max = 0\nnumeric_fault_flags_equals = 0\n" + WAIVER)
        scenario(os.path.join(tmp, "lava-fail.toml"), "lava-fail", "variance_reduction_min = 1e9\n" + WAIVER)
        db = os.path.join(tmp, "r.sqlite")
        env = dict(os.environ, RIG_CONFIG="", RIG_DB="", RIG_PORT="", XDG_CONFIG_HOME=tmp)
        run = subprocess.run([args.rig, "run", tmp, "--format", "lava", "--db", db, "--dut", "SN-LAVA-1",
                              "--emulator", args.emulator], capture_output=True, text=True, env=env)
        if run.returncode != 1:
            failures.append(f"rig run exit {run.returncode}, expected 1 (one scenario fails)\n{run.stderr}")
        try:
            recorded = dispatcher_results(run.stdout, signal, handle_testcase, signal_match)
        except (TestError, JobError) as e:
            print(f"FAIL: lava-dispatcher refused a signal: {e}\n{run.stdout}")
            return 1
        runs = json.loads(subprocess.run([args.rig, "runs", "--db", db, "--json"], capture_output=True, text=True,
                                         env=env, check=True).stdout)["runs"]
        expected = 0
        for r in runs:
            for c in r["criteria"]:
                expected += 1
                key = (r["scenario"], c["metric"])
                got = recorded.get(key)
                if got is None:
                    failures.append(f"{key}: not recognised by the dispatcher's pattern")
                    continue
                want = "pass" if c["pass"] else "fail"
                if got["result"] != want:
                    failures.append(f"{key}: result {got['result']}, stored {want}")
                if c["value"] is None:
                    if "measurement" in got:
                        failures.append(f"{key}: a measurement for a value that was not measured")
                    continue
                if "measurement" not in got or abs(got["measurement"] - c["value"]) > 1e-9 * max(1.0, abs(c["value"])):
                    failures.append(f"{key}: measurement {got.get('measurement')}, stored {c['value']}")
                if got.get("units") != c["unit"]:
                    failures.append(f"{key}: units {got.get('units')!r}, stored {c['unit']!r}")
        if expected < 6:
            failures.append(f"only {expected} criteria stored: the scenarios did not run ({run.stderr})")
        if len(recorded) != expected:
            failures.append(f"{len(recorded)} test cases recognised, {expected} criteria stored")
        if "dut SN-LAVA-1" not in run.stdout:
            failures.append("the identity line (dut) is not in the LAVA output")

        # The test definition, as a dispatcher runs it.
        definition = os.path.join(args.source, "lab", "lava", "rig-acceptance.yaml")
        # The dispatcher copies lava_test_shell into the overlay and makes the scripts executable.
        tools = os.path.join(tmp, "lava_test_shell")
        shutil.copytree(shell_dir, tools)
        for name in os.listdir(tools):
            path = os.path.join(tools, name)
            if os.path.isfile(path):
                os.chmod(path, 0o755)
        params = {"RIG": args.rig, "SCENARIOS": tmp, "DB": db, "DUT": "SN-LAVA-2",
                  "JUNIT": os.path.join(tmp, "lava.xml")}
        rc, out, err = run_definition(definition, args.source, tools, args.emulator, dict(params, PORT=f"emulator"))
        seen = dispatcher_results(out, signal, handle_testcase, signal_match)
        if rc != 0 or len(seen) != expected or ("lava-fail", "variance_reduction") not in seen:
            failures.append(f"the test definition: exit {rc}, {len(seen)} test cases (want {expected})\n{out}\n{err}")
        rc, out, err = run_definition(definition, args.source, tools, args.emulator, dict(params, PORT="pty:/dev/does-not-exist"))
        raised = [m.group(2) for m in signal.finditer(out) if m.group(1) == "TESTRAISE"]
        if rc == 0 or not raised or "infrastructure error (exit 3)" not in raised[0]:
            failures.append(f"the test definition on a missing port: exit {rc}, TESTRAISE {raised}\n{out}\n{err}")
    for f in failures:
        print("FAIL:", f)
    if not failures:
        print(f"lava-dispatcher's signal pattern recognised all {expected} criteria with result, measurement and units")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

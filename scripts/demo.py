#!/usr/bin/env python3
"""make demo: write the core sample mission and validate it through qgis_process.

Outputs (all under --out, default build/demo/):
  mission/               the sample mission (core/io/sample_mission.py)
  validation.json        the threeline:validatemission report (OUTPUT)
  qgis_process.json      the qgis_process --json answer
"""

import argparse
import json
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _import_threeline():
    """`make demo` puts the folder holding the threeline symlink on PYTHONPATH;
    otherwise make one in build/pythonpath."""
    try:
        import threeline  # noqa: F401
    except ImportError:
        folder = os.path.join(REPO, "build", "pythonpath")
        os.makedirs(folder, exist_ok=True)
        link = os.path.join(folder, "threeline")
        if not os.path.lexists(link):
            os.symlink(REPO, link)
        sys.path.insert(0, folder)
    from threeline.core.io.sample_mission import write_sample_mission

    return write_sample_mission


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(REPO, "build", "demo"))
    ap.add_argument("--qgis-process", default="/usr/bin/qgis_process.bin")
    args = ap.parse_args(argv)

    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    mission = _import_threeline()(os.path.join(out, "mission"))
    report = os.path.join(out, "validation.json")
    cmd = [args.qgis_process, "--json", "run", "threeline:validatemission", "--",
           "MISSION={}".format(os.path.dirname(mission)), "OUTPUT={}".format(report)]
    env = dict(os.environ)
    env.setdefault("QT_QPA_PLATFORM", "offscreen")
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with open(os.path.join(out, "qgis_process.json"), "w", encoding="utf-8") as f:
        f.write(proc.stdout)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        print("demo: qgis_process failed with exit code {}".format(proc.returncode))
        if os.path.exists(report):
            print(open(report, encoding="utf-8").read())
        return 1

    answer = json.loads(proc.stdout)
    results = answer["results"]
    with open(report, encoding="utf-8") as f:
        doc = json.load(f)
    print("demo: mission     {}".format(mission))
    print("demo: algorithm   {} (provider {}, QGIS {})".format(
        answer["algorithm_details"]["id"], answer["provider_details"]["name"], answer.get("qgis_version", "?")))
    print("demo: OK          {}".format(results["OK"]))
    print("demo: N_PROBLEMS  {}".format(results["N_PROBLEMS"]))
    for p in doc["problems"]:
        print("demo:   {}: {}:{}: {}".format(p.get("severity"), p.get("file"), p.get("line"), p.get("message")))
    print("demo: report      {}".format(report))
    if not (results["OK"] and doc["ok"]):
        print("demo: the sample mission is not valid")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Real-time figures of execute-scan over the SAI Redis keys against arm-sim (issue 15).

  scripts/bench-redis.py build/bin [--load] [--out DIR] [--path PATH.json] [--faults]

Starts its own redis-server on a free loopback port (SCHED_FIFO like the two loops when it may),
then runs the same path
  1. in process (--arm sim),
  2. over Redis in lock step,
  3. over Redis in real time at 1 kHz,
and, with --faults, every arm-sim fault and a SIGKILL of the controller in real time on the
short transverse excerpt. --load runs a compiler build (robus itself, ccache off, -j2) during
the real-time runs. Prints a Markdown table and writes DIR/bench-redis.json.
"""
import argparse, json, os, shutil, signal, socket, subprocess, sys, tempfile, time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def fifo(cmd, prio):
    return (["chrt", "-f", str(prio)] + cmd) if shutil.which("chrt") and os.geteuid() == 0 else cmd


class Redis:
    def __init__(self, work):
        self.port = free_port()
        self.proc = subprocess.Popen(fifo(["redis-server", "--port", str(self.port), "--bind", "127.0.0.1", "--save", "",
                                           "--appendonly", "no", "--loglevel", "warning", "--dir", work], 20),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(100):
            if subprocess.run(["redis-cli", "-p", str(self.port), "ping"], capture_output=True).returncode == 0:
                break
            time.sleep(0.05)
        self.url = f"redis://127.0.0.1:{self.port}"

    def stop(self):
        self.proc.terminate()
        self.proc.wait()


def arm_sim(bin_dir, redis, work, name, extra):
    ready = os.path.join(work, name + ".ready")
    summary = os.path.join(work, name + "-sim.json")
    for f in (ready, summary):
        if os.path.exists(f):
            os.remove(f)
    p = subprocess.Popen([os.path.join(bin_dir, "arm-sim"), "--redis", redis.url, "-o", ready, "--summary", summary,
                          "--no-images", "-q"] + extra, stderr=open(os.path.join(work, name + "-sim.log"), "w"))
    for _ in range(400):
        if os.path.exists(ready) and os.path.getsize(ready) > 0:
            return p, summary
        if p.poll() is not None:
            raise SystemExit(f"arm-sim {name} did not start: " + open(os.path.join(work, name + "-sim.log")).read())
        time.sleep(0.05)
    raise SystemExit("arm-sim did not become ready")


def stop(p, wait_s=0.0):
    time.sleep(wait_s)
    p.send_signal(signal.SIGTERM)
    p.wait()


def scan(bin_dir, work, name, path, arm_args, background=False):
    out, summary = os.path.join(work, name + ".h5"), os.path.join(work, name + ".json")
    cmd = [os.path.join(bin_dir, "execute-scan"), path, "--no-images", "--record-rate", "100", "-o", out, "--force",
           "--summary", summary, "-q"] + arm_args
    if background:
        return subprocess.Popen(cmd, stderr=subprocess.DEVNULL), summary
    rc = subprocess.run(cmd, stderr=open(os.path.join(work, name + ".err"), "w")).returncode
    return rc, (json.load(open(summary)) if os.path.exists(summary) else None)


def start_load(work):
    d = os.path.join(work, "load-build")
    env = dict(os.environ, CCACHE_DISABLE="1")
    subprocess.run(["cmake", "-S", ROOT, "-B", d, "-DCMAKE_BUILD_TYPE=Release", "-DROBUS_BUILD_TESTS=OFF"],
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    return subprocess.Popen(["cmake", "--build", d, "-j2"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=env, start_new_session=True)


def mm(v):
    return "/".join(f"{1e3 * x:.3f}" for x in v)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bin")
    ap.add_argument("--out", default=None)
    ap.add_argument("--path", default=os.path.join(ROOT, "examples/paths/soft-tissue-flank-excerpt.json"))
    ap.add_argument("--load", action="store_true", help="run a compiler build during the real-time runs")
    ap.add_argument("--faults", action="store_true", help="also every fault and SIGKILL in real time")
    ap.add_argument("--skip-reference", action="store_true", help="skip the in-process and lock-step runs")
    ap.add_argument("--watchdog-ms", type=float, default=10.0, help="arm-sim's command watchdog in the real-time runs")
    a = ap.parse_args()
    work = a.out or tempfile.mkdtemp(prefix="bench-redis-")
    os.makedirs(work, exist_ok=True)
    redis = Redis(work)
    results = {"path": os.path.relpath(a.path, ROOT), "load": a.load, "watchdog_ms": a.watchdog_ms, "runs": {},
               "faults": {}}
    rows = []
    try:
        if not a.skip_reference:
            rc, s = scan(a.bin, work, "in-process", a.path, [])
            results["runs"]["in-process"] = s
            p, sim = arm_sim(a.bin, redis, work, "lockstep", ["--lockstep"])
            rc, s = scan(a.bin, work, "lockstep", a.path, ["--arm", redis.url, "--lockstep"])
            stop(p, 0.7)
            results["runs"]["lockstep"] = s
        load = start_load(work) if a.load else None
        try:
            wd = ["--watchdog-ms", str(a.watchdog_ms)]
            p, sim = arm_sim(a.bin, redis, work, "realtime", wd)
            rc, s = scan(a.bin, work, "realtime", a.path, ["--arm", redis.url])
            stop(p, 0.2)
            s["arm_sim"] = json.load(open(sim))
            results["runs"]["realtime"] = s
            if a.faults:
                short = os.path.join(ROOT, "examples/paths/transverse-excerpt.json")
                for fault in ["ft-dropout", "ft-nan", "ft-freeze", "state-nan", "latency:40", "drop-commands",
                              "disconnect"]:
                    name = "rt-" + fault.split(":")[0]
                    p, sim = arm_sim(a.bin, redis, work, name, ["--inject", fault + "@9.8"] + wd)
                    rc, s = scan(a.bin, work, name, short, ["--arm", redis.url])
                    stop(p, 0.3)
                    simj = json.load(open(sim))
                    ok = subprocess.run(["h5dump", "-H", os.path.join(work, name + ".h5")],
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode == 0
                    ev = [e for e in s["safety_events"] if e["stop"]] if s else []
                    f = simj["faults"][0]
                    results["faults"][fault] = {
                        "exit": rc, "stop_kind": ev[-1]["kind"] if ev else None,
                        "detect_ms": 1e3 * (ev[-1]["t_s"] - f["injected_at_s"]) if ev and f["injected"] else None,
                        "fault_to_release_ms": f.get("fault_to_release_ms"), "fault_to_rest_ms": f.get("fault_to_rest_ms"),
                        "peak_force_after_N": f.get("peak_force_after_fault_N"), "session_reads": ok}
                # SIGKILL of the controller mid-scan: the driver's watchdog holds the arm.
                p, sim = arm_sim(a.bin, redis, work, "rt-kill", wd)
                c, _ = scan(a.bin, work, "rt-kill", short, ["--arm", redis.url], background=True)
                time.sleep(9.0)
                c.kill()
                c.wait()
                stop(p, 1.5)
                simj = json.load(open(sim))
                h = simj["holds"][0] if simj["holds"] else {}
                results["faults"]["SIGKILL"] = {"exit": -9, "stop_kind": "driver watchdog",
                                                "detect_ms": simj["hold_latency_ms"],
                                                "fault_to_release_ms": simj["hold_latency_ms"],
                                                "fault_to_rest_ms": h.get("to_rest_ms"),
                                                "peak_force_after_N": simj["peak_force_N"],
                                                "session_reads": None}
        finally:
            if load:
                os.killpg(load.pid, signal.SIGTERM)
                load.wait()
    finally:
        redis.stop()
    print(f"path {results['path']}, load: {'a compiler build (-j2)' if a.load else 'none'}, "
          f"arm-sim watchdog {a.watchdog_ms} ms\n")
    print("| run | completed | position error mean x/y/z (mm) | force error mean x/y/z (N) | peak force (N) |")
    print("|---|---|---|---|---|")
    for k, s in results["runs"].items():
        if s:
            print(f"| {k} | {s['completed']} | {mm(s['position_error_mean_m'])} | "
                  f"{'/'.join(f'{x:.3f}' for x in s['force_error_mean_N'])} | {s['peak_force_N']:.2f} |")
    rt = results["runs"].get("realtime")
    if rt and "link" in rt.get("arm", {}):
        t = rt["arm"]["link"]["timing"]
        print(f"\nreal time: {t['cycles']} cycles ({t['cycles'] / 1000:.1f} s), missed deadlines {t['missed_deadlines']} "
              f"({100 * t['missed_share']:.3f} %), worst run {t['worst_missed_in_row']}; period median "
              f"{t['period']['median_ms']:.3f} ms, p99 {t['period']['p99_ms']:.3f} ms, max {t['period']['max_ms']:.2f} ms; "
              f"round trip median {t['round_trip']['median_ms']:.3f} ms, p99 {t['round_trip']['p99_ms']:.3f} ms, "
              f"max {t['round_trip']['max_ms']:.2f} ms")
        st = rt["arm_sim"]["timing"]["period"]
        print(f"arm-sim loop: period median {st['median_ms']:.3f} ms, p99 {st['p99_ms']:.3f} ms, max {st['max_ms']:.2f} ms; "
              f"overruns {rt['arm_sim']['overruns']}, watchdog trips {rt['arm_sim']['watchdog_trips']}")
    if results["faults"]:
        print("\n| fault (real time) | exit | stop | detected after (ms) | to release (ms) | to rest (ms) | peak force after (N) | session reads |")
        print("|---|---|---|---|---|---|---|---|")
        for k, f in results["faults"].items():
            fmt = lambda v: "—" if v is None else (f"{v:.1f}" if isinstance(v, float) else str(v))
            print(f"| {k} | {f['exit']} | {f['stop_kind']} | {fmt(f['detect_ms'])} | {fmt(f['fault_to_release_ms'])} | "
                  f"{fmt(f['fault_to_rest_ms'])} | {fmt(f['peak_force_after_N'])} | {fmt(f['session_reads'])} |")
    json.dump(results, open(os.path.join(work, "bench-redis.json"), "w"), indent=1)
    print(f"\n{work}/bench-redis.json")


if __name__ == "__main__":
    main()

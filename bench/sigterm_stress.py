"""SIGTERM `tipiano prior build` at random moments late in its run (30–110 % of an undisturbed
run, where it writes the prior's pair through a staging folder), many times, each binary given
in turn: how many runs the signal ended, and how many left a name of ours behind (`.tipiano-…`
or `.….tmp` carrying that process's id). `tests/interrupted_cli.rs` interrupts at 14 moments;
this looks for a race that a few moments miss.

    python3 bench/sigterm_stress.py DATASET RUNS BINARY...

DATASET: a small dataset with a split (`tipiano corpus generate --out D --pieces 3 --seed 3`,
then `tipiano split --dataset D --ratios 1/1/1`); its prior is rewritten. Seeded (0)."""
import os
import random
import shutil
import signal
import subprocess
import sys
import time

dataset, runs, binaries = sys.argv[1], int(sys.argv[2]), sys.argv[3:]


def leftovers(pid):
    found = []
    for root, dirs, files in os.walk(dataset):
        for name in dirs + files:
            ours = name.startswith(".") and (name.endswith(".tmp") or name.startswith(".tipiano-"))
            if ours and name != ".tipiano.lock" and (f".{pid}-" in name or f"-{pid}-" in name):
                found.append(os.path.join(root, name))
    return found


def undisturbed(binary):
    started = time.time()
    subprocess.run([binary, "prior", "build", "--dataset", dataset], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.time() - started


run_s = {b: sorted(undisturbed(b) for _ in range(5))[2] for b in binaries}
rng = random.Random(0)
ended = {b: 0 for b in binaries}
left = {b: 0 for b in binaries}
for _ in range(runs):
    for b in binaries:
        delay = rng.uniform(0.3, 1.1) * run_s[b]
        p = subprocess.Popen([b, "prior", "build", "--dataset", dataset],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        p.send_signal(signal.SIGTERM)
        if p.wait() == -signal.SIGTERM:
            ended[b] += 1
        found = leftovers(p.pid)
        if found:
            left[b] += 1
            print(f"{b} left {found}", flush=True)
            for path in found:
                shutil.rmtree(path) if os.path.isdir(path) else os.remove(path)
for b in binaries:
    print(f"{b}: {run_s[b] * 1000:.0f} ms a run undisturbed; {runs} runs, {ended[b]} ended by "
          f"SIGTERM, {left[b]} left something behind")

"""``python -m tools.soak --seconds N``: every campaign runs, briefly, and the figures are honest."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from tools import soak


def test_a_five_second_soak_prints_its_figures_and_finds_nothing_wrong():
    """Run as from the command line (its own process: the peak RSS is the soak's alone)."""
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=str(root), SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")
    done = subprocess.run([sys.executable, "-m", "tools.soak", "--seconds", "5", "--seed", "3"], cwd=root, env=env,
                          capture_output=True, text=True, timeout=120)
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["failures"] == [] and done.returncode == 0
    assert report["soak_crashes"] == 0 and report["undetected_corruptions"] == 0 and report["noise_1pct_ok"]
    # (a hostile host's replies may all sit behind a REQUEST it sent first, so the fuzz's replies
    # are not counted on here: the campaign's own probes, in "failures", prove the server served)
    assert report["fuzz_hosts_served"] >= 2 and report["fuzz_commands"] > 0 and report["soak_frames"] > 500
    assert report["noise_commands"] >= 100 and report["noise_retransmissions"] > 0     # the noise hit
    assert report["damaged_frames"] >= 10_000                 # at least one block of 20,000 frames
    assert report["corruption_passed"] + report["damaged_frames"] >= report["corruption_frames"]
    assert report["tek_flood_bytes_accepted"] > 0
    assert 0 < report["soak_max_rss_mb"] <= 300
    assert report["total_s"] < 30


def test_the_corruption_check_finds_a_frame_that_passes_but_differs():
    """The counter is not blind: with no damage every frame passes and matches; a frame whose
    CRC was recomputed over changed bytes (what an undetected corruption is) is counted."""
    from firmware import protocol as P

    rng = np.random.default_rng(1)
    pool = [P.encode_command(P.FunctionId.DELETE_SEGMENT, s) for s in (1, 2, 3)]
    damaged, passed, bad = soak.corruption_block(rng, 0, 1000, 0.0, pool)
    assert (damaged, passed, bad) == (0, 1000, 0)
    damaged, passed, bad = soak.corruption_block(rng, 0, 2000, 0.05, pool)
    assert damaged > 1000 and passed + damaged >= 2000 and bad == 0
    forged = P.encode_frame(P.FrameType.COMMAND, P.encode_command(P.FunctionId.DELETE_SEGMENT, 9), 5, 0)
    assert soak.check_passed([P.FrameDecoder().feed(forged)[0]], 0, [(P.FrameType.COMMAND, pool[0])] * 10) == 1

"""The README's benchmark figures, written from a full run's results (``benchmarks/results/latest.json``).

The README holds them between ``<!-- benchmark figures: start -->`` and ``<!-- benchmark figures:
end -->``; ``python benchmarks/run.py --update-readme`` rewrites that block from the run it just
made, and ``python benchmarks/readme_figures.py`` from the committed results. The test suite checks
that the README's block is this module's text of the committed results, so a figure in the README is
always one the benchmark measured.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "benchmarks" / "results" / "latest.json"
START, END = "<!-- benchmark figures: start -->", "<!-- benchmark figures: end -->"
_BLOCK = re.compile(re.escape(START) + r"\n(.*?)" + re.escape(END), re.S)


def _get(results: dict[str, Any], *keys: str) -> Any:
    value: Any = results
    for key in keys:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def figures_text(results: dict[str, Any]) -> str:
    """The block's Markdown lines for ``results`` (a full run of ``benchmarks/run.py``); a section
    the run does not hold is left out."""
    environment = results.get("environment", {})
    lines = [
        f"Latest full run ({environment.get('date_utc', '?')}, commit {environment.get('git_commit', '?')}, "
        f"{environment.get('machine', '?')}; `benchmarks/results/latest.json`):",
        "",
    ]
    accuracy = [_get(results, "accuracy", angles, "J_rel") for angles in ("spherical", "paper")]
    if all(value is not None for value in accuracy):
        lines.append(
            f"- Pinocchio and the analytic model agree to {max(accuracy):.1e} (J, relative) over "
            f"{_get(results, 'accuracy', 'configurations')} configurations; batched analytic Jacobians "
            f"{_get(results, 'jacobians', 'throughput_over_pinocchio_path', 'analytic_batch'):.1f}× the "
            "Pinocchio path's throughput."
        )
    composed = _get(results, "composed_loop", "over_bare_pinocchio_median")
    if composed is not None:
        bare = _get(results, "composed_loop", "per_step_cpu_us", "bare_pinocchio", "median_us")
        lines.append(
            f"- The composed loop per step against the bare Pinocchio calls ({bare:.2f} µs): default run "
            f"{composed['composed_loop']:.2f}×, qp on the actuated plant with the default limits "
            f"{composed['composed_loop_qp']:.2f}×"
            + "".join(
                f", {label} {composed[name]:.2f}×"
                for name, label in (
                    ("composed_loop_damped", "damped"),
                    ("composed_loop_weighted", "weighted"),
                    ("composed_loop_euler", "Euler"),
                    ("composed_loop_paper_angles", "paper angles"),
                )
                if name in composed
            )
            + "."
        )
    perturbed = _get(results, "composed_loop", "perturbed_over_unperturbed_median")
    if perturbed is not None:
        lines.append(
            "- Noise, a delay and a stuck joint together against the same run without (goal ≤ "
            f"{_get(results, 'composed_loop', 'goal_perturbed')}): "
            + ", ".join(
                f"{label} {perturbed[name]:.2f}×"
                for name, label in (
                    ("composed_loop", "the default run's loop"),
                    ("composed_loop_qp", "qp's"),
                    ("composed_loop_refine2", "refine 2's"),
                    ("simulate", "`simulate` of the default run"),
                    ("simulate_qp", "of qp"),
                )
                if name in perturbed
            )
            + "."
        )
    pink = _get(results, "peer_pink", "over_pink")
    if pink is not None:
        lines.append(
            f"- Against pink's step (daqp) on the paper path: the per-call min_norm step "
            f"{pink['dualmm_min_norm']:.2f}×, the per-call qp step {pink['dualmm_qp']:.2f}×; inside "
            f"`simulate`: min_norm {pink['simulate_min_norm']:.3f}×, qp {pink['simulate_qp']:.3f}×."
        )
    throughput = _get(results, "simulation", "steps_per_second")
    if throughput:
        lines.append(f"- `simulate` throughput: {max(throughput.values()):.3g} steps/s (one run).")
    batch = _get(results, "batch", "best_steps_per_second")
    if batch is not None:
        lines.append(f"- `simulate_batch`: {batch / 1e6:.2f} × 10⁶ simulated steps/s on every core.")
    mujoco = _get(results, "mujoco_plant", "plant_over_mj_step")
    if mujoco is not None:
        lines.append(f"- The MuJoCo plant: a control period {mujoco:.2f}× its `mj_step` calls alone.")
    cold = _get(results, "composed_loop", "cold_start")
    if cold is not None and all(part in cold for part in ("cold", "warm", "first_qp")):
        warm = cold["warm"]["process_cpu_s"]
        lines.append(
            f"- The first `dualmm simulate --no-plots --no-html` on an empty cache: "
            f"{cold['cold']['process_cpu_s']:.1f} s of CPU, compiling; warm {warm:.2f} s; the first "
            f"`--solver qp` run after it {cold['first_qp']['process_cpu_s'] - warm:.1f} s more than warm."
        )
    first = _get(results, "first_run", "default_run_cpu_s")
    if first is not None:
        lines.append(f"- The warm default `dualmm simulate` with figures and replay: {first:.2f} s of CPU.")
    return "\n".join(lines)


def readme_block(text: str) -> str | None:
    """The README's block (between the markers), or None."""
    match = _BLOCK.search(text)
    return None if match is None else match.group(1).removesuffix("\n")


def update_readme(results: dict[str, Any], readme: Path = README) -> None:
    """Rewrite the README's block from ``results``."""
    text = readme.read_text(encoding="utf-8")
    if readme_block(text) is None:
        raise SystemExit(f"{readme} has no {START} … {END} block")
    new = _BLOCK.sub(lambda _: f"{START}\n{figures_text(results)}\n{END}", text)
    readme.write_text(new, encoding="utf-8")


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else RESULTS
    update_readme(json.loads(path.read_text(encoding="utf-8")))
    print(f"rewrote the benchmark figures of {README} from {path}")


if __name__ == "__main__":
    main()

"""The speed and accuracy goals (issues 7 and 11) checked against a run's results, the printed table and
the plot."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import sweep_throughput

ACCURACY_GOAL = 1e-12
BATCH_THROUGHPUT_GOAL = 10.0  # analytic batched ≥ 10× the looped Pinocchio path
STEP_OVER_BARE_GOAL = 6.0  # the public per-call min_norm step ≤ 6× the bare Pinocchio calls
SIMULATE_OVER_BARE_GOAL = 3.0  # simulate's min_norm step, logging included, ≤ 3× the bare calls
MIN_NORM_OVER_PINK_GOAL = 0.05  # simulate's min_norm step ≤ 0.05× pink's step
QP_OVER_PINK_GOAL = 0.25  # simulate's qp step, bounds active (the fast scenario), ≤ 0.25× pink's
REFINEMENT_OVER_PLAIN_GOAL = 1.5  # one Gauss–Newton correction ≤ 1.5× the plain step (issue 18)
SIMULATION_GROWTH_GOAL = 1.5  # per-step time, longest run over shortest: flat within the machine's noise
VARIANT_RUNS = {
    "composed_loop_damped": "damped on the actuated plant",
    "composed_loop_weighted": "weighted on the actuated plant",
    "composed_loop_euler": "Euler's integration on the actuated plant",
    "composed_loop_paper_angles": "the paper's angles on the actuated plant",
}
"""The default run's variants of the composed_loop section (issue 22: each ≤ 0.6× bare)."""
STEP_QP_OVER_BARE_GOAL = 10.0  # the public per-call qp step with the default limits ≤ 10× the bare calls
HOSTED_GOALS = {
    "formation_twist": ("loop_over_bare", 1.0, "formation+twist (actuated, min_norm), composed loop"),
    "youbot5_object_pose_qp": ("loop_over_bare", 2.0, "youBot5 object pose with qp, composed loop"),
    "pillar_qp": ("simulate_over_bare", 5.0, "the pillar scene with qp (coal's rows on the host), simulate"),
}
"""The hosted_runs section's goals (issue 22): case → (figure, goal, label)."""
PERTURBED_RUNS = {
    "composed_loop": "composed loop, default run",
    "composed_loop_qp": "composed loop, qp with the default limits",
    "composed_loop_refine2": "composed loop, refine 2",
    "simulate": "simulate, default run",
    "simulate_qp": "simulate, qp with the default limits",
}
"""The runs of the composed_loop section measured with and without the perturbations (issue 22)."""


def goals(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Every goal as {name, value, goal, met}."""
    rows = []

    def add(name: str, value: float, goal: float, at_least: bool = False) -> None:
        met = value >= goal if at_least else value <= goal
        rows.append(
            {"name": name, "value": value, "goal": f"{'≥' if at_least else '≤'} {goal:g}", "met": met}
        )

    for angles in ("spherical", "paper"):
        figures = results["accuracy"][angles]
        # J entry by entry over max(1, |J|): 1e-12 absolute on entries up to 1, relative above (the
        # angle rows reach ~100 near a singular direction, where 1e-12 absolute is a few ulp)
        for key in ("J_rel", "h_abs"):
            add(f"accuracy {angles} {key}", figures[key], ACCURACY_GOAL)
    add(
        "analytic batch throughput / Pinocchio path",
        results["jacobians"]["throughput_over_pinocchio_path"]["analytic_batch"],
        BATCH_THROUGHPUT_GOAL,
        at_least=True,
    )
    add(
        "simulate min_norm step / bare Pinocchio calls",
        results["control_step"]["over_bare_pinocchio"]["simulate_min_norm"],
        SIMULATE_OVER_BARE_GOAL,
    )
    if "composed_loop" in results:
        add(
            "composed loop, default run (actuated, min_norm) per step / bare Pinocchio calls (CPU, median)",
            results["composed_loop"]["over_bare_pinocchio_median"]["composed_loop"],
            results["composed_loop"]["goal"],
        )
        add(
            "composed loop, qp on the actuated plant with the default limits per step / bare Pinocchio "
            "calls (CPU, median)",
            results["composed_loop"]["over_bare_pinocchio_median"]["composed_loop_qp"],
            results["composed_loop"]["goal_qp"],
        )
        for run, label in VARIANT_RUNS.items():
            if run in results["composed_loop"]["over_bare_pinocchio_median"]:
                add(
                    f"composed loop, {label} per step / bare Pinocchio calls (CPU, median)",
                    results["composed_loop"]["over_bare_pinocchio_median"][run],
                    results["composed_loop"]["goal_damped"],
                )
        cold = results["composed_loop"].get("cold_start", {})
        if "first_qp" in cold:
            comp = results["composed_loop"]
            add(
                "cold start: the default `dualmm simulate --no-plots --no-html` on an empty cache, "
                "process CPU [s]",
                cold["cold"]["process_cpu_s"],
                comp["goal_cold_cpu_s"],
            )
            add("warm start: the same on the filled cache, process CPU [s]", cold["warm"]["process_cpu_s"],
                comp["goal_warm_cpu_s"])  # fmt: skip
            add(
                "first qp run (`--solver qp`) after the default run, process CPU more than the warm run [s]",
                cold["first_qp"]["process_cpu_s"] - cold["warm"]["process_cpu_s"],
                comp["goal_first_qp_more_cpu_s"],
            )
        if "refine2_over_refine0_median" in results["composed_loop"]:
            add(
                "composed loop, refine 2 per step / refine 0 (the default run, CPU, median)",
                results["composed_loop"]["refine2_over_refine0_median"],
                results["composed_loop"]["goal_refine"],
            )
        perturbed = results["composed_loop"].get("perturbed_over_unperturbed_median", {})
        for run, label in PERTURBED_RUNS.items():
            if run in perturbed:
                add(
                    f"noise + delay + stuck joint / the same run without: {label} (CPU, median)",
                    perturbed[run],
                    results["composed_loop"]["goal_perturbed"],
                )
    add(
        "public per-call min_norm step / bare Pinocchio calls",
        results["control_step"]["over_bare_pinocchio"]["step_min_norm"],
        STEP_OVER_BARE_GOAL,
    )
    add(
        "public per-call qp step with the default limits (Configuration, task, CombinedLimits, command, "
        "update, integrate) / bare Pinocchio calls",
        results["control_step"]["over_bare_pinocchio"]["step_qp"],
        STEP_QP_OVER_BARE_GOAL,
    )
    for case, (figure, goal, label) in HOSTED_GOALS.items():
        if case in results.get("hosted_runs", {}):
            add(
                f"{label} per step / bare Pinocchio calls (CPU, median)",
                results["hosted_runs"][case][figure],
                goal,
            )
    add(
        "simulate min_norm step / pink step",
        results["peer_pink"]["over_pink"]["simulate_min_norm"],
        MIN_NORM_OVER_PINK_GOAL,
    )
    add(
        "simulate qp step / pink step, bounds active (fast scenario)",
        results["peer_pink"]["over_pink"]["simulate_qp_fast"],
        QP_OVER_PINK_GOAL,
    )
    add(
        "one refinement / plain step (Pinocchio + solve)",
        results["refinement"]["per_refinement_over_plain"]["1"],
        REFINEMENT_OVER_PLAIN_GOAL,
    )
    add(
        "simulate per-step time, longest / shortest run",
        results["simulation"]["growth"],
        SIMULATION_GROWTH_GOAL,
    )
    if "collision" in results:
        add(
            "qp step with ≤ 16 collision rows / without",
            results["collision"]["step_ratio"],
            results["collision"]["goal_ratio"],
        )
    if "mujoco_plant" in results:
        add(
            "MuJoCo plant control period / its mj_step calls alone (CPU, median, worse of two robots)",
            results["mujoco_plant"]["plant_over_mj_step"],
            results["mujoco_plant"]["goal"],
        )
    if "sweep" in results:
        rows += sweep_throughput.goals(results["sweep"])
    if "batch" in results:
        batch = results["batch"]
        add(
            "simulate_batch, paper scenario, actuated plant, min_norm: steps/s on every core",
            batch["best_steps_per_second"],
            batch["goal_steps_per_second"],
            True,
        )
        add(
            "simulate_batch, the same with qp and the default limits: steps/s on every core",
            batch["best_qp_steps_per_second"],
            batch["goal_qp_steps_per_second"],
            True,
        )
    if "batch_dask" in results:
        dask = results["batch_dask"]
        add(
            "batch on Dask: 2 workers' speed-up over 1",
            dask["speedup_1_to_2_workers"],
            dask["goals"]["speedup"],
            True,
        )
        add(
            "batch on Dask: 1 worker's time / one local call − 1",
            dask["dask_overhead"],
            dask["goals"]["overhead"],
        )
    if "first_run" in results:
        add(
            "warm default `dualmm simulate` (figures + replay), CPU of the process tree [s]",
            results["first_run"]["default_run_cpu_s"],
            results["first_run"]["goal_cpu_s"],
        )
    return rows


def _us(timing: dict[str, Any]) -> str:
    return f"{timing['min_us']:.2f} µs (median {timing['median_us']:.2f})"


def table(results: dict[str, Any]) -> str:
    """A Markdown table of every figure, then the goals."""
    env = results["environment"]
    lines = [
        f"dualmm benchmarks ({results['mode']} run), {env['date_utc']}, commit {env['git_commit']}",
        f"{env['machine']}; Python {env['python']}, numpy {env['numpy']}, Pinocchio {env['pinocchio']}, "
        f"pink {env['pink']}, daqp {env['daqp']}, qpsolvers {env['qpsolvers']}",
        "",
        "| section | figure | value |",
        "|---|---|---|",
    ]
    acc = results["accuracy"]
    for angles in ("spherical", "paper"):
        a = acc[angles]
        lines += [
            f"| accuracy ({acc['configurations']} q, {angles}) | max abs ΔJ / rel ΔJ / abs Δh | "
            f"{a['J_abs']:.1e} / {a['J_rel']:.1e} / {a['h_abs']:.1e} "
            f"(largest entry {a['J_largest_entry']:.1f}) |",
            f"| accuracy ({angles}) | rel. error vs central FD (ε = {acc['fd_step']:g}): "
            "Pinocchio / analytic | "
            f"{a['fd_pinocchio_rel']:.1e} / {a['fd_analytic_rel']:.1e} |",
        ]
    jac = results["jacobians"]
    for name, timing in jac["per_configuration"].items():
        ratio = jac["throughput_over_pinocchio_path"][name]
        lines.append(f"| Jacobian per configuration | {name} | {_us(timing)}; throughput ×{ratio:.2f} |")
    step = results["control_step"]
    for name, timing in step["per_step"].items():
        lines.append(
            f"| control step ({step['steps']} steps) | {name} | {_us(timing)}; "
            f"×{step['over_bare_pinocchio'][name]:.1f} bare |"
        )
    for name, timing in step["parts_of_min_norm_step"].items():
        lines.append(f"| parts of the min_norm step | {name} | {_us(timing)} |")
    peer = results["peer_pink"]
    for name, timing in peer["per_step"].items():
        lines.append(
            f"| peer (pink {peer['pink_version']}) | {name} | {_us(timing)}; "
            f"×{peer['over_pink'][name]:.2f} pink |"
        )
    for scenario, key in (("paper", "qp_statuses"), ("fast", "qp_statuses_fast")):
        counts = ", ".join(f"{status} {n}" for status, n in sorted(peer[key].items()))
        lines.append(f"| peer | qp statuses, {scenario} scenario | {counts} |")
    refine = results["refinement"]
    for name, timing in refine["per_step"].items():
        lines.append(
            f"| refinement ({refine['steps']} steps) | {name} | {_us(timing)}; "
            f"max |e(k+1) − W e(k)| {refine['law_residual'][name]:.1e} |"
        )
    for n, ratio in refine["per_refinement_over_plain"].items():
        lines.append(f"| refinement | one of {n} corrections / plain step | ×{ratio:.2f} |")
    sim = results["simulation"]
    for name, timing in sim["per_step"].items():
        lines.append(
            f"| simulate ({sim['solver']}, logging) | {name} steps | {_us(timing)} per step; "
            f"{sim['steps_per_second'][name]:.0f} steps/s |"
        )
    if "collision" in results:
        col = results["collision"]
        for name, timing in col["timings"].items():
            lines.append(
                f"| collision ({col['states']} states, {col['rows']['median']:g} rows median) | {name} | "
                f"{_us(timing)} |"
            )
    if "composed_loop" in results:
        comp = results["composed_loop"]
        for name, timing in comp["per_step_cpu_us"].items():
            lines.append(
                f"| composed loop ({comp['steps']} steps, CPU) | {name} | {timing['median_us']:.3f} µs "
                f"median, {timing['min_us']:.3f} min; ×{comp['over_bare_pinocchio_median'][name]:.2f} bare |"
            )
        for name, entry in comp.get("cold_start", {}).items():
            lines.append(
                f"| composed loop, {name} cache | first call; whole `dualmm simulate` | "
                f"{entry['first_call_cpu_s']:.2f} s; {entry['process_cpu_s']:.2f} s CPU (cache hits "
                f"{entry['cache_hits']}, misses {entry['cache_misses']}) |"
            )
    if "mujoco_plant" in results:
        for case in results["mujoco_plant"]["cases"].values():
            medians = case["per_period_us_median"]
            lines.append(
                f"| MuJoCo plant ({case['robot']}, {case['substeps']} substeps, CPU) | control period; its "
                f"mj_step calls alone | {medians['plant_step']:.0f} µs; {medians['mj_step']:.0f} µs "
                f"(×{case['plant_over_mj_step']:.2f}) |"
            )
    if "sweep" in results:
        lines += sweep_throughput.table_rows(results["sweep"])
    if "first_run" in results:
        first = results["first_run"]
        for name, value in first["median_cpu_s"].items():
            lines.append(
                f"| first run (warm cache, CPU, median of {first['repeats']}) | {name} | {value:.2f} s |"
            )
        for name, value in first["phases_cpu_s"].items():
            lines.append(f"| first run, its phases (one process, CPU) | {name} | {value:.3f} s |")
    lines += ["", "| goal | value | target | met |", "|---|---|---|---|"]
    for goal in results["goals"]:
        lines.append(
            f"| {goal['name']} | {goal['value']:.3g} | {goal['goal']} | {'yes' if goal['met'] else 'NO'} |"
        )
    return "\n".join(lines)


def plot(results: dict[str, Any], path: Path) -> None:
    """Four panels: accuracy, Jacobian speed, control step vs pink, simulate per step vs length."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
    env = results["environment"]
    figure.suptitle(f"dualmm benchmarks ({results['mode']}), {env['date_utc']}, {env['machine']}", fontsize=9)

    ax = axes[0, 0]
    keys = ("J_abs", "J_rel", "h_abs", "fd_pinocchio_rel", "fd_analytic_rel")
    for offset, angles in ((-0.2, "spherical"), (0.2, "paper")):
        values = [max(results["accuracy"][angles][key], 1e-17) for key in keys]
        ax.bar([i + offset for i in range(len(keys))], values, width=0.4, label=angles)
    ax.axhline(ACCURACY_GOAL, color="k", ls="--", lw=0.8, label="goal 1e-12")
    ax.set_yscale("log")
    ax.set_xticks(
        range(len(keys)), ["|ΔJ|", "|ΔJ|/max(1,|J|)", "|Δh|", "FD Pinocchio", "FD analytic"], fontsize=8
    )
    ax.set_title("accuracy: Pinocchio vs analytic, both vs finite differences", fontsize=9)
    ax.legend(fontsize=8)

    ax = axes[0, 1]
    timings = results["jacobians"]["per_configuration"]
    ax.bar(list(timings), [t["min_us"] for t in timings.values()], color="tab:green")
    ax.set_yscale("log")
    ax.set_ylabel("µs per configuration")
    ax.set_title("formation Jacobian (h, J)", fontsize=9)
    ax.tick_params(axis="x", labelsize=8)

    ax = axes[1, 0]
    steps = dict(results["control_step"]["per_step"])
    steps["simulate_qp_fast"] = results["peer_pink"]["per_step"]["simulate_qp_fast"]
    steps["pink_daqp"] = results["peer_pink"]["per_step"]["pink_daqp"]
    names = list(steps)
    colours = {"bare_pinocchio": "grey", "numpy_floor": "tab:olive", "pink_daqp": "tab:red"}
    ax.bar(names, [steps[n]["min_us"] for n in names], color=[colours.get(n, "tab:blue") for n in names])
    pink_us, bare_us = steps["pink_daqp"]["min_us"], steps["bare_pinocchio"]["min_us"]
    for level, label in (
        (STEP_OVER_BARE_GOAL * bare_us, f"goal per-call min_norm: {STEP_OVER_BARE_GOAL:g}× bare"),
        (SIMULATE_OVER_BARE_GOAL * bare_us, f"goal simulate min_norm: {SIMULATE_OVER_BARE_GOAL:g}× bare"),
        (MIN_NORM_OVER_PINK_GOAL * pink_us, f"goal simulate min_norm: {MIN_NORM_OVER_PINK_GOAL:g}× pink"),
        (QP_OVER_PINK_GOAL * pink_us, f"goal simulate qp (fast): {QP_OVER_PINK_GOAL:g}× pink"),
    ):
        ax.axhline(level, ls="--", lw=0.8, color="k")
        ax.text(len(names) - 0.5, level, label, fontsize=7, ha="right", va="bottom")
    ax.set_ylabel("µs per control step")
    ax.set_title(
        "control step (per call; simulate's trusted loop) vs bare Pinocchio calls and pink", fontsize=9
    )
    ax.tick_params(axis="x", labelsize=8, rotation=20)

    ax = axes[1, 1]
    sim = results["simulation"]
    lengths = [int(n) for n in sim["per_step"]]
    ax.plot(lengths, [t["min_us"] for t in sim["per_step"].values()], "o-", label="min")
    ax.plot(lengths, [t["median_us"] for t in sim["per_step"].values()], "s--", label="median")
    ax.set_xscale("log")
    ax.set_ylim(bottom=0)
    ax.set_xlabel("steps per run")
    ax.set_ylabel("µs per step")
    ax.set_title("simulate (paper scenario, logging): cost per step vs length", fontsize=9)
    ax.legend(fontsize=8)
    figure.savefig(path, dpi=110)
    plt.close(figure)

"""``erik evaluate``: the paper's evaluation (§4) at any scale, local pool or dask cluster.

Exit statuses (docs/evaluation.md): 0 done; 2 bad input (options, a folder of another
run, a damaged or foreign file, a folder in use, a file that cannot be written); 75
interrupted and resumable (the dask scheduler was lost); 1 a chunk whose worker died on
every attempt; 130 Ctrl-C; 143 / 129 SIGTERM / SIGHUP (temporary files removed first).
"""

from __future__ import annotations

import shlex
import sys

import click

from erik._atomic import Terminated, terminate_as_interrupt
from erik.evaluation.failures import EXIT_RESUMABLE, ChunkFailedError, RunInterruptedError
from erik.evaluation.job import FiguresUnavailableError, prepare_evaluation
from erik.evaluation.options import OptionValueError
from erik.evaluation.run import samples_per_second

from ._options import symmetric_option, with_symmetric_flag


@click.command("evaluate")
@click.option(
    "--skeleton",
    "-s",
    "skeletons",
    multiple=True,
    default=("C",),
    show_default=True,
    help="Preset name (A–G, C-DH) or skeleton file (.json/.toml, .usd/.usda); repeat for several.",
)
@click.option(
    "--solver",
    "solvers",
    multiple=True,
    default=("erik",),
    show_default=True,
    help="Registered solver name (see `erik solvers`); repeat for several.",
)
@click.option(
    "--solver-option",
    "solver_options",
    multiple=True,
    metavar="SOLVER:KEY=VALUE",
    help="Construction option of one solver, e.g. dls400:flip_targets=true; repeatable.",
)
@click.option(
    "--hyperparameter",
    "-H",
    "hyper",
    multiple=True,
    metavar="KEY=VALUE",
    help="Hyperparameter shared by every solver, e.g. error_aggravation=1.2 (radians where angles).",
)
@click.option(
    "--posture-steps",
    default="paper",
    show_default=True,
    help="Values per swept joint: 'paper' (close to the paper's counts), N, or N1,N2,… per swept joint.",
)
@click.option(
    "--target-steps",
    default="paper",
    show_default=True,
    help="Values per yaw/pitch/roll over [−π, π]: 'paper' (21,17,21 = 7497), N, or Y,P,R.",
)
@click.option("--unique-targets", is_flag=True, help="Drop target triples that repeat an earlier rotation.")
@click.option(
    "--out",
    "-o",
    "out",
    default="erik-evaluation",
    show_default=True,
    type=click.Path(file_okay=False),
    help="Output folder (created; an existing run with the same parameters is resumed).",
)
@click.option(
    "--jobs",
    "-j",
    type=click.IntRange(min=1),
    default=None,
    help="Local worker processes [default: every core]; 1 solves in this process.",
)
@click.option(
    "--scheduler",
    metavar="ADDRESS",
    default=None,
    help="Run the chunks on a dask.distributed cluster, e.g. tcp://10.0.0.5:8786.",
)
@click.option(
    "--postures-per-chunk",
    type=click.IntRange(min=1),
    default=None,
    help="Postures per chunk [default: ≈20 000 samples per chunk].",
)
@click.option(
    "--dls-filter/--no-dls-filter",
    default=True,
    show_default=True,
    help="With a dls* solver, also run dls100_nopost for the paper's filter (§4.0.4).",
)
@click.option(
    "--paper-flip/--no-paper-flip",
    default=True,
    show_default=True,
    help="Give dls* solvers flip_targets=true (the paper's §4.0.4 target flip) unless set by --solver-option.",
)
@click.option("--figures/--no-figures", default=True, show_default=True, help="Write PNG figures (needs matplotlib).")
@symmetric_option()
def evaluate(
    skeletons: tuple[str, ...],
    solvers: tuple[str, ...],
    solver_options: tuple[str, ...],
    hyper: tuple[str, ...],
    posture_steps: str,
    target_steps: str,
    unique_targets: bool,
    out: str,
    jobs: int | None,
    scheduler: str | None,
    postures_per_chunk: int | None,
    dls_filter: bool,
    paper_flip: bool,
    figures: bool,
    symmetric_endpoint: bool | None,
) -> None:
    """Run the paper's evaluation: postures × target orientations per skeleton and solver.

    Writes per-sample results (samples/*.npz), summary.md, table8.csv, table9.csv and
    figures/*.png into OUT. Interrupted? Run the same command again: finished chunks
    are kept.

    Example: erik evaluate -s C --solver erik --posture-steps 3 --target-steps 5 -o out
    """
    root = click.get_current_context().find_root().obj or {}
    argv = list(root.get("argv", sys.argv[1:]))
    command = "erik " + " ".join(shlex.quote(a) for a in argv[argv.index("evaluate") :]) if "evaluate" in argv else ""
    hyper = with_symmetric_flag(hyper, symmetric_endpoint)
    try:  # validates everything before anything is written
        job = prepare_evaluation(
            skeletons, solvers, solver_options, hyperparameter_changes=hyper, posture_steps=posture_steps,
            target_steps=target_steps, unique_targets=unique_targets, out=out, jobs=jobs, scheduler=scheduler,
            postures_per_chunk=postures_per_chunk, dls_filter=dls_filter, paper_flip=paper_flip, figures=figures,
            command=command,
        )  # fmt: skip
    except OptionValueError as exc:
        raise click.BadParameter(str(exc), param_hint=exc.option) from None
    except FiguresUnavailableError as exc:
        raise click.UsageError(str(exc)) from None
    plan, hp = job.plan, job.plan.hyperparameters
    for si, sk in enumerate(plan.skeletons):
        click.echo(f"skeleton {sk.name}: {len(plan.postures[si])} postures × {len(plan.targets)} targets")
    click.echo(
        f"solvers: {', '.join(s.label for s in plan.solvers)}; α = {hp.error_aggravation}; "
        f"{plan.n_samples:,} samples in {len(plan.chunks)} chunks"
        + (f"; resuming, {job.done_chunks} chunks already done" if job.resuming else "")
    )
    where = f"dask scheduler {scheduler}" if scheduler else f"{jobs or 'all'} local process(es)"
    kept = f"finished chunks are kept in {out}; run the same command again to resume"
    try:
        # SIGTERM / SIGHUP (a batch system's kill, a closed terminal) unwind like Ctrl-C, so
        # that workers stop and every temporary file being written is removed
        with terminate_as_interrupt():
            with click.progressbar(length=job.remaining_samples, label=f"solving on {where}", show_eta=True,
                                   show_pos=True, file=sys.stderr) as bar:  # fmt: skip
                outcome = job.run(progress=bar.update)
    except Terminated as exc:
        exc.note = kept  # printed by erik's main after "erik: interrupted (SIGTERM)"
        raise
    except KeyboardInterrupt:
        click.echo(f"\n{kept}", err=True)
        raise
    except RunInterruptedError as exc:
        click.echo(f"erik: interrupted: {exc}", err=True)
        raise click.exceptions.Exit(EXIT_RESUMABLE) from None
    except ChunkFailedError as exc:
        click.echo(f"erik: error: {exc}", err=True)
        raise click.exceptions.Exit(1) from None
    report = outcome.report
    rate = samples_per_second(report.computed_samples, report.wall_seconds)
    click.echo(
        f"{report.computed_chunks} chunks solved ({report.skipped_chunks} already done) in {report.wall_seconds:.1f} s "
        f"= {rate:,.0f} samples/s ({report.backend}, {report.workers} worker(s))"
    )
    if report.retried_chunks:
        click.echo(f"{report.retried_chunks} chunk attempt(s) repeated after a worker process died")
    if report.cleaned:
        click.echo(f"removed {len(report.cleaned)} temporary file(s) left by killed runs")
    click.echo(f"{'skeleton':<9}{'solver':<36}{'subset':<10}{'combined':>10}{'orient.':>10}{'w_p·ε_post':>12}")
    for r in outcome.table9:
        click.echo(f"{r['skeleton']:<9}{r['solver']:<36}{r['subset']:<10}{r['combined_mean']:>10.5f}"
                   f"{r['orientation_mean']:>10.5f}{r['posture_weighted_mean']:>12.5f}")  # fmt: skip
    click.echo(f"summary: {out}/summary.md (α = {hp.error_aggravation})")


COMMANDS = [evaluate]

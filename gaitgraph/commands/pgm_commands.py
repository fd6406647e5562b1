"""``gaitgraph infer``, ``gaitgraph compare-backends`` and ``gaitgraph plot graph`` (SPEC §8):
reading the options (graph, evidence, contexts) and printing; the comparison with exact
inference is :mod:`gaitgraph.backend_comparison`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from gaitgraph.errors import UserError
from gaitgraph.options import parse_option_value, split_scoped_option
from gaitgraph.output import emit_json, json_option

__all__ = ["compare_backends", "infer", "plot_graph"]

PRESETS = ("fig5", "kent2021")

# Ranges (lo, hi) the random contexts of compare-backends are drawn from. The presets'
# inputs: E = average obstacle height in m, B = desired curvature in 1/m. Other graphs'
# inputs default to [0, 1] unless --context-range says otherwise.
_PRESET_CONTEXT_RANGES = {"E": (0.0, 0.1), "B": (-1.0, 1.0)}

_graph_option = click.option(
    "--graph",
    "graph_name",
    required=True,
    metavar="SPEC|FILE.bif|FILE.uai|fig5|kent2021",
    help="A preset name, a spec file (.json/.toml) or a network file (.bif/.uai, optionally .gz).",
)
_evidence_option = click.option(
    "--evidence",
    "evidence_items",
    multiple=True,
    metavar="NAME=VALUE",
    help="Observe a variable (repeatable); VALUE is a state name or a state index.",
)

_weights_option = click.option(
    "--weights",
    type=click.Path(dir_okay=False),
    default=None,
    help="safetensors weights (default: beside the spec, or the shipped preset weights).",
)
_option_option = click.option(
    "--option",
    "options",
    multiple=True,
    metavar="KEY=VALUE",
    help="Backend option, e.g. width=64 (beam) or num_samples=4000 (sample, pyro).",
)


def load_cli_graph(name: str, weights: str | None, *, need_weights: bool = True):
    """The graph named on the command line; says on stderr when presets are untrained."""
    import pgm

    if name in PRESETS:
        from training.models import PRESETS as SHIPPED
        from training.models import pretrained_path

        spec_file = pretrained_path(name)
        if spec_file.is_file():
            return pgm.load_graph(spec_file, weights, require_weights=need_weights)
        graph = SHIPPED[name].factory(seed=0)()
        if weights is not None:
            pgm.load_weights(graph, weights)
        elif need_weights:
            click.echo(
                f"gaitgraph: note: no trained weights for '{name}' "
                f"(training/data/models/{name}.safetensors not found); "
                "using untrained networks initialised from seed 0",
                err=True,
            )
        return graph
    path = Path(name)
    if not path.exists():
        raise UserError(
            f"--graph: {name!r} is neither a preset ({', '.join(PRESETS)}) nor an existing file"
        )
    from pgm.formats import network_format, read_graph

    # the library's suffix rule (.bif / .uai, optionally .gz), so that every file
    # pgm.formats.read_graph reads is read here by the same reader
    kind = network_format(path)
    if kind is not None:
        if weights is not None:
            raise UserError(f"--weights: a {kind} network holds its tables; give no weights")
        return read_graph(path)
    return pgm.load_graph(path, weights, require_weights=need_weights)


def parse_evidence(items: tuple[str, ...], graph) -> dict[str, Any]:
    """``NAME=VALUE`` items as evidence name → value; VALUE a state name, else an index.

    A state's name is its value as text (``10``, ``hi``); a number that names no state
    is read as a 0-based index into the variable's states.
    """
    evidence: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name or not text:
            raise UserError(f"--evidence: expected NAME=VALUE, got {item!r}")
        if name not in graph.variable_names:
            raise UserError(
                f"--evidence: unknown variable {name!r} (given {text!r}; "
                f"variables: {', '.join(graph.variable_names)})"
            )
        if name in evidence:
            raise UserError(f"--evidence: variable {name!r} observed twice")
        values = graph.variable(name).values
        named = [v for v in values if str(v) == text]
        if named:
            evidence[name] = named[0]
            continue
        try:
            index = int(text)
        except ValueError:
            index = None
        if index is None or not 0 <= index < len(values):
            raise UserError(
                f"--evidence: {text!r} is not a state of variable {name!r} "
                f"(states: {', '.join(str(v) for v in values)}; or an index 0..{len(values) - 1})"
            )
        evidence[name] = values[index]
    return evidence


def _number(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise UserError(f"{what}: {text!r} is not a number") from None


def _parse_contexts(items: tuple[str, ...], particle_weights: str | None):
    import pgm

    values: dict[str, list[float]] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise UserError(f"--context: expected NAME=VALUE[,VALUE...], got {item!r}")
        values[name] = [_number(t, f"--context {name}") for t in text.split(",")]
    weights = None
    if particle_weights is not None:
        weights = [_number(t, "--particle-weights") for t in particle_weights.split(",")]
    return pgm.Context.particles(values, weights)


def _parse_options(items: tuple[str, ...]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise UserError(f"--option: expected KEY=VALUE, got {item!r}")
        out[key] = parse_option_value(text)
    return out


@click.command("infer")
@_graph_option
@_weights_option
@click.option("--backend", default="exact", show_default=True, help="Backend name.")
@click.option("--top-k", "top_k", type=click.IntRange(min=1), default=1, show_default=True)
@click.option(
    "--context",
    "contexts",
    multiple=True,
    metavar="NAME=VALUE[,VALUE...]",
    help="A context input; several comma-separated values are particles.",
)
@click.option("--particle-weights", default=None, metavar="W,...", help="Weights of the particles.")
@_evidence_option
@click.option(
    "--evidence-file",
    "evidence_file",
    type=click.Path(dir_okay=False),
    default=None,
    metavar="FILE.evid",
    help="UAI evidence file (plain 'n v1 x1 ...' or one-sample '1 n v1 x1 ...'): "
    "variable and value indices. Answers as a UAI task (JSON adds method and exact).",
)
@click.option(
    "--query",
    type=click.Choice(["map", "marginals", "pr"]),
    default="map",
    show_default=True,
    help="map: the top-k assignments; marginals: p(x | evidence) of every unobserved "
    "variable and log Z (--backend exact, or sample for a Monte-Carlo estimate); "
    "pr: log Z (nats) and log10 Z, as a UAI task.",
)
@click.option(
    "--write-result",
    "write_result",
    type=click.Path(dir_okay=False),
    default=None,
    metavar="FILE",
    help="Write the answer in the UAI competition's format (.MAR, .PR or .MAP).",
)
@_option_option
@json_option
def infer(
    graph_name: str,
    weights: str | None,
    backend: str,
    top_k: int,
    contexts: tuple[str, ...],
    particle_weights: str | None,
    evidence_items: tuple[str, ...],
    evidence_file: str | None,
    query: str,
    write_result: str | None,
    options: tuple[str, ...],
    as_json: bool,
) -> None:
    """Most probable assignments of a factor graph at a context, best first (or marginals).

    elapsed_ms is the wall time of one inference call (factor networks + search), timed
    after one untimed warm-up call so that it excludes first-call costs. With
    --evidence-file, --write-result or --query pr the query is a UAI task, answered by
    exact tensor-network contraction in one timed call (no warm-up).
    """
    import pgm

    graph = load_cli_graph(graph_name, weights)
    context = _parse_contexts(contexts, particle_weights)
    evidence = parse_evidence(evidence_items, graph)
    if evidence_file is not None or write_result is not None or query == "pr":
        from gaitgraph.uai_query import evidence_indices, run_uai_query

        if contexts or graph.contexts:
            raise UserError("a UAI task takes a graph of tables without context inputs")
        observed = evidence_indices(graph, evidence, evidence_file)
        parsed = _parse_options(options)
        run_uai_query(graph, query, observed, backend, top_k, parsed, write_result, as_json)
        return
    if query == "marginals":
        _print_marginals(graph, context, evidence, backend, _parse_options(options), as_json)
        return
    from gaitgraph.backend_comparison import timed_ms

    be = pgm.make_backend(backend, **_parse_options(options))
    result, elapsed_ms = timed_ms(lambda: pgm.infer(graph, context, top_k, be, evidence=evidence))
    data = result.to_dict()
    # the backend found nothing of positive probability and the candidates are exact's
    # (pgm.infer's fallback): said, never passed off as the backend's own answer
    fallback = result.stats.get("fallback")
    if as_json:
        out = {"backend": data["backend"], "candidates": data["candidates"]}
        if evidence:
            out["evidence"] = evidence
        if fallback is not None:
            out["fallback"] = fallback
        emit_json({**out, "elapsed_ms": elapsed_ms})
        return
    names = [n for n in graph.variable_names if n not in evidence]
    if fallback is not None:
        click.echo(
            f"gaitgraph: note: backend {backend!r} found no assignment of positive "
            f"probability; the candidates below are {fallback}'s (fallback)",
            err=True,
        )
    shown = backend if fallback is None else f"{backend} (fallback: {fallback})"
    click.echo(f"backend {shown}: {len(result)} candidates in {elapsed_ms:.3f} ms")
    click.echo("  ".join(["rank", "log_pot", "prob", *names]))
    for i, c in enumerate(data["candidates"], 1):
        vals = [_fmt(c["assignment"][n]) for n in names]
        click.echo("  ".join([str(i), f"{c['log_potential']:.4f}", f"{c['prob']:.4f}", *vals]))


MARGINAL_METHODS = {"exact": "exact", "sample": "sample"}  # --backend → marginals method


def _print_marginals(graph, context, evidence, backend, options, as_json) -> None:
    import pgm

    if backend not in MARGINAL_METHODS:
        raise UserError(
            f"--query marginals: computed by --backend exact (sum-product) or sample "
            f"(Monte-Carlo estimate), not {backend!r}"
        )
    allowed = {"exact": {"memory_budget"}, "sample": {"memory_budget", "num_samples", "seed"}}
    bad = sorted(set(options) - allowed[backend])
    if bad:
        raise UserError(
            f"--query marginals --backend {backend}: no option {bad[0]!r} "
            f"(options: {', '.join(sorted(allowed[backend]))})"
        )
    from gaitgraph.backend_comparison import timed_ms

    method = MARGINAL_METHODS[backend]
    result, elapsed_ms = timed_ms(
        lambda: pgm.marginals(graph, context, evidence, method=method, **options)
    )
    data = result.to_dict(graph)
    if as_json:
        emit_json({**data, "elapsed_ms": elapsed_ms})
        return
    shown = ", ".join(f"{k}={_fmt(v)}" for k, v in evidence.items()) or "none"
    click.echo(
        f"marginals ({method}) given evidence {shown}: log Z = {result.log_partition:.6f} "
        f"in {elapsed_ms:.3f} ms"
    )
    for name, probs in data["marginals"].items():
        cells = "  ".join(f"{state}={p:.4f}" for state, p in probs.items())
        click.echo(f"  {name}: {cells}")


def _fmt(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


@click.command("compare-backends")
@_graph_option
@_weights_option
@click.option(
    "--backends",
    default="exact,enumerate,beam,sample,pyro",
    show_default=True,
    help="Comma-separated backend names.",
)
@click.option(
    "--contexts", "num_contexts", type=click.IntRange(min=1), default=50, show_default=True
)
@click.option("--top-k", "top_k", type=click.IntRange(min=1), default=5, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True, help="Seeds the random contexts.")
@click.option(
    "--context-range",
    "ranges",
    multiple=True,
    metavar="NAME=LO:HI",
    help="Range of a context input (presets: E=0:0.1 m, B=-1:1 1/m; others 0:1).",
)
@click.option(
    "--option",
    "options",
    multiple=True,
    metavar="BACKEND.KEY=VALUE",
    help="Backend option, e.g. beam.width=64.",
)
@_evidence_option
@json_option
def compare_backends(
    graph_name: str,
    weights: str | None,
    backends: str,
    num_contexts: int,
    top_k: int,
    seed: int,
    ranges: tuple[str, ...],
    options: tuple[str, ...],
    evidence_items: tuple[str, ...],
    as_json: bool,
) -> None:
    """Compare backends with exact over N random contexts (and the same evidence).

    Per backend: top-1 agreement with exact, top-k overlap (|set ∩ exact's| / k), mean
    and largest top-1 regret (exact's best log-potential minus the backend's, nats),
    median latency, and how many contexts fell back to exact (the backend found no
    assignment of positive probability). The agreement, overlap and regret cover the
    contexts the backend answered itself (none: null / "-"); the latency covers all.
    Options for exact (--option exact.KEY=VALUE) apply to the reference as well. On a
    graph with no context inputs the N runs are repeats.
    """
    import pgm
    from gaitgraph.backend_comparison import compare_with_exact, random_contexts

    graph = load_cli_graph(graph_name, weights)
    evidence = parse_evidence(evidence_items, graph)
    names = [b.strip() for b in backends.split(",") if b.strip()]
    for n in names:
        if n not in pgm.BACKENDS:
            raise UserError(
                f"unknown backend {n!r}; known backends: {', '.join(sorted(pgm.BACKENDS))}"
            )
    # exact is always configurable: it is the reference even when not listed
    per_backend: dict[str, dict[str, Any]] = {n: {} for n in [*names, "exact"]}
    for item in options:
        be_name, opt, text = split_scoped_option(item, "BACKEND")
        if be_name not in per_backend:
            raise UserError(
                "--option: expected BACKEND.KEY=VALUE for a listed backend or exact "
                f"(the reference), got {item!r}"
            )
        per_backend[be_name][opt] = parse_option_value(text)
    bounds = {c: _PRESET_CONTEXT_RANGES.get(c, (0.0, 1.0)) for c in graph.contexts}
    for item in ranges:
        name, sep, text = item.partition("=")
        lo, colon, hi = text.partition(":")
        if not sep or not colon or name not in bounds:
            raise UserError(
                f"--context-range: expected NAME=LO:HI for a graph context, got {item!r}"
            )
        bounds[name] = (_number(lo, "--context-range"), _number(hi, "--context-range"))
    contexts = random_contexts(bounds, num_contexts, seed)
    compared = [(n, per_backend[n]) for n in names]
    rows = compare_with_exact(graph, compared, contexts, top_k, evidence, per_backend["exact"])
    if as_json:
        emit_json(
            {
                "graph": graph_name,
                "contexts": num_contexts,
                "top_k": top_k,
                "seed": seed,
                "evidence": evidence,
                "reference": {"backend": "exact", "options": per_backend["exact"]},
                "backends": rows,
            }
        )
        return
    click.echo(f"{graph_name}: {num_contexts} random contexts (seed {seed}), top-{top_k}, vs exact")
    click.echo(
        f"{'backend':<10} {'top1 agree':>10} {'topk overlap':>12} {'regret':>8} "
        f"{'max regret':>10} {'median ms':>10} {'fallbacks':>9}"
    )
    for r in rows:
        if "error" in r:
            click.echo(f"{r['backend']:<10} cannot serve: {r['error']}")
            continue
        cells = [
            _cell(r["top1_agreement"], 10, ".3f"),
            _cell(r["topk_overlap"], 12, ".3f"),
            _cell(r["top1_regret"], 8, ".4f"),
            _cell(r["top1_regret_max"], 10, ".4f"),
            _cell(r["median_ms"], 10, ".3f"),
            f"{r['fallbacks']:>9d}",
        ]
        click.echo(f"{r['backend']:<10} " + " ".join(cells))
    if any(r.get("fallbacks") for r in rows):
        click.echo(
            "fallbacks: contexts where the backend found no assignment of positive "
            "probability and exact answered; agreement and regret leave them out"
        )


def _cell(value: float | None, width: int, spec: str) -> str:
    return f"{'-':>{width}}" if value is None else f"{value:>{width}{spec}}"


@click.command("graph")
@_graph_option
@click.option(
    "--out",
    "out_file",
    type=click.Path(dir_okay=False),
    default=None,
    help="PNG file (a .dot suffix writes DOT text instead).",
)
@click.option("--dot", "dot_file", type=click.Path(dir_okay=False), default=None, help="DOT file.")
@json_option
def plot_graph(graph_name: str, out_file: str | None, dot_file: str | None, as_json: bool) -> None:
    """Draw a factor graph to PNG and/or Graphviz DOT text."""
    import pgm

    if out_file is None and dot_file is None:
        raise UserError("plot graph: give --out FILE.png and/or --dot FILE.dot")
    graph = load_cli_graph(graph_name, None, need_weights=False)
    written = []
    if out_file is not None and Path(out_file).suffix.lower() == ".dot":
        dot_file, out_file = out_file, None
    if out_file is not None:
        written.append(str(pgm.draw_png(graph, out_file)))
    if dot_file is not None:
        Path(dot_file).write_text(pgm.to_dot(graph), encoding="utf-8")
        written.append(str(dot_file))
    if as_json:
        emit_json({"out": written})
    else:
        for w in written:
            click.echo(f"wrote {w}")

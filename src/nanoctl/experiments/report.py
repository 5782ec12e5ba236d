"""The report: ``report.md`` and ``report.html`` from the experiments' summaries.

First the claims summary (how many hold, do not hold, are not testable) and a
table of contents; then every claim of every experiment beside our figure,
whether it holds and why; then, per experiment, its tables, figures, notes and
the departures from the paper in the code it runs (the ``# Deviation:``
comments, STYLE.md Sec. 5). Numbers are rounded to four significant digits,
with the unit their key names (``settle_time_s = 3.03 s``). ``report.html`` is
one self-contained file: the figures are embedded as data URIs.
"""

from __future__ import annotations

import ast
import base64
import html
import io
import math
import re
import tokenize
from pathlib import Path
from typing import Any

__all__ = ["write_report", "collect_deviations", "experiment_modules", "format_value"]

_SRC = Path(__file__).resolve().parents[1]
_DEVIATION = re.compile(r"^#\s*Deviation:\s*(.*)")
#: Modules of the reporting machinery: never sources of a paper's deviation.
_NOT_SCIENCE = {"nanoctl.experiments.registry", "nanoctl.experiments.report", "nanoctl.experiments.plotting",
                "nanoctl.config", "nanoctl.errors", "nanoctl._lazy",
                "nanoctl", "nanoctl.envs", "nanoctl.experiments.executor"}  # the package root re-exports everything


# ------------------------------------------------------------------ deviations
def _comment_deviations(path: Path) -> list[tuple[int, str]]:
    """``(line, text)`` of each ``# Deviation:`` *comment* of a file (tokenized, so strings and docstrings
    that mention the word never match), continuation comment lines joined."""
    try:
        tokens = list(tokenize.generate_tokens(io.StringIO(path.read_text()).readline))
    except (OSError, tokenize.TokenError, SyntaxError, UnicodeDecodeError):
        return []
    comments = [(t.start[0], t.start[1], t.string) for t in tokens if t.type == tokenize.COMMENT]
    by_line = {ln: (col, s) for ln, col, s in comments}
    out = []
    for ln, col, s in comments:
        m = _DEVIATION.match(s)
        if not m:
            continue
        text = [m.group(1).strip()]
        j = ln + 1
        while j in by_line and by_line[j][0] == col and not _DEVIATION.match(by_line[j][1]) \
                and re.match(r"^#\s+\S", by_line[j][1]):
            text.append(by_line[j][1].lstrip("#").strip())
            j += 1
        out.append((ln, " ".join(text)))
    return out


def _module_file(mod: str) -> Path | None:
    rel = Path(*mod.split(".")[1:])
    if not rel.parts:  # the package itself (``from nanoctl import __version__``): the API, not a paper's science
        return None
    for cand in (_SRC / rel.with_suffix(".py"), _SRC / rel / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def experiment_modules(name: str) -> list[str]:
    """The ``nanoctl`` modules an experiment's module imports, directly or through others (its own first)."""
    start = f"nanoctl.experiments.{name}"
    seen: list[str] = []
    todo = [start]
    while todo:
        mod = todo.pop(0)
        if mod in seen or mod in _NOT_SCIENCE:
            continue
        f = _module_file(mod)
        if f is None:
            continue
        seen.append(mod)
        try:
            tree = ast.parse(f.read_text())
        except (OSError, SyntaxError):
            continue
        pkg = mod if f.name == "__init__.py" else mod.rsplit(".", 1)[0]
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(pkg.split(".")[: len(pkg.split(".")) - node.level + 1] + ([base] if base else []))
                if base.startswith("nanoctl"):
                    todo.append(base)
                    todo += [f"{base}.{a.name}" for a in node.names]  # `from nanoctl.control import linear`
            elif isinstance(node, ast.Import):
                todo += [a.name for a in node.names if a.name.startswith("nanoctl")]
    return seen


def collect_deviations(modules: list[str] | None = None) -> list[tuple[str, int, str]]:
    """``(file, line, text)`` of each ``# Deviation:`` comment, in ``modules`` (dotted names) or under
    ``src/nanoctl`` when None (continuation lines joined)."""
    if modules is None:
        paths = sorted(_SRC.rglob("*.py"))
    else:
        paths = [p for p in (_module_file(m) for m in modules) if p is not None]
    out = []
    for path in paths:
        for ln, text in _comment_deviations(path):
            out.append((str(path.relative_to(_SRC.parent)), ln, text))
    return out


# ------------------------------------------------------------------ numbers and cells
_UNITS = [("_per_s", "1/s"), ("_nm_s", "nm/s"), ("_m_s", "m/s"), ("_N_m", "N m"), ("_ms", "ms"), ("_us", "us"),
          ("_nm", "nm"), ("_um", "um"), ("_px", "px"), ("_deg", "deg"), ("_rad", "rad"), ("_Hz", "Hz"),
          ("_pct", "%"), ("_J", "J"), ("_N", "N"), ("_m", "m"), ("_s", "s"), ("_K", "K")]


def _unit_of(key: str) -> str:
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return unit
    return ""


def _num(v: float) -> str:
    """Four significant digits; integers of any size as they are; an exponent only outside 1e-3..1e6."""
    if not math.isfinite(v):
        return "n/a"
    if v == 0:
        return "0"
    a = abs(v)
    if 1e-3 <= a < 1e6:
        digits = max(0, 3 - int(math.floor(math.log10(a))))
        s = f"{v:.{digits}f}"
        return s.rstrip("0").rstrip(".") if "." in s else s
    return re.sub(r"e([-+])0*(\d)", r"e\1\2", f"{v:.4g}")


_LONG_FLOAT = re.compile(r"(?<![\w.])-?\d+\.\d{5,}(?:[eE][-+]?\d+)?(?![\w.])")


def _round_text(s: str) -> str:
    """Round the long floats inside a text (``1.4578707208`` -> ``1.458``)."""
    return _LONG_FLOAT.sub(lambda m: _num(float(m.group(0))), s)


def format_value(v: Any, key: str = "") -> str:
    """A readable cell: rounded numbers with the unit their key names, ``name = value unit`` for mappings."""
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    unit = _unit_of(key)
    if isinstance(v, int):
        return f"{v} {unit}".strip()
    if isinstance(v, float):
        return f"{_num(v)} {unit}".strip() if math.isfinite(v) else "n/a"
    if isinstance(v, dict):
        parts = []
        for k, x in v.items():
            if isinstance(x, dict):
                parts.append(f"{k}: (" + format_value(x) + ")")
            else:
                name = str(k)
                u = _unit_of(name)
                shown = name[: -len(next(s for s, un in _UNITS if un == u))] if u else name
                parts.append(f"{shown} = {format_value(x, name)}")
        return "; ".join(parts)
    if isinstance(v, (list, tuple)):
        return ", ".join(format_value(x, key) for x in v)
    return _round_text(str(v))


_fmt = format_value


def _holds(v: Any) -> str:
    return {True: "holds", False: "does not hold", None: "not testable"}.get(v, str(v))


def _md_table(columns: list[str], rows: list[list[Any]]) -> list[str]:
    esc = lambda s: format_value(s).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows]
    return lines


def _html_table(columns: list[str], rows: list[list[Any]], cls: str = "") -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(format_value(c))}</td>" for c in r) + "</tr>" for r in rows)
    c = f" class='{cls}'" if cls else ""
    return f"<table{c}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _anchor(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def _data_uri(path: Path) -> str | None:
    try:
        data = path.read_bytes()
    except OSError:
        return None
    mime = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}.get(
        path.suffix.lower(), "application/octet-stream")
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def _claims_count(summaries: list[dict[str, Any]]) -> dict[str, int]:
    claims = [c for s in summaries for c in s.get("claims", [])]
    return {"claims": len(claims), "hold": sum(c.get("holds") is True for c in claims),
            "do not hold": sum(c.get("holds") is False for c in claims),
            "not testable": sum(c.get("holds") is None for c in claims)}


# ------------------------------------------------------------------ the report
def write_report(out_root: Path, summaries: list[dict[str, Any]]) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` under ``out_root``; return their paths."""
    out_root = Path(out_root)
    quick = any(s.get("quick") for s in summaries)
    n = _claims_count(summaries)
    summary_line = (f"{n['claims']} claims of the papers: {n['hold']} hold, {n['do not hold']} do not hold, "
                    f"{n['not testable']} are not testable here.")
    sections = ([("Claims of the papers against our figures", "claims"), ("Runs", "runs")]
                + [(f"{s['experiment']}: {s.get('title', '')} ({s.get('paper', '')})", s["experiment"])
                   for s in summaries])
    md: list[str] = ["# nanoctl reproduction report", "", f"**{summary_line}**", ""]
    hb: list[str] = ["<h1>nanoctl reproduction report</h1>", f"<p class='summary'><strong>{html.escape(summary_line)}"
                     "</strong></p>"]
    if quick:
        note = ("**Quick run** (`--quick`): shortened configurations for a smoke test; "
                "the figures below are not the full reproduction.")
        md += [note, ""]
        hb.append("<p><strong>Quick run</strong> (--quick): shortened configurations for a smoke test; "
                  "the figures below are not the full reproduction.</p>")
    earlier = [s["experiment"] for s in summaries if s.get("from_earlier_run")]
    if earlier:
        t = f"Results of {', '.join(earlier)} are from an earlier run into this folder."
        md += [t, ""]
        hb.append(f"<p>{html.escape(t)}</p>")
    md += ["## Contents", ""] + [f"- [{t}](#{_anchor(t)})" for t, _ in sections] + [""]
    hb += ["<nav><h2>Contents</h2><ul>"
           + "".join(f"<li><a href='#{a}'>{html.escape(t)}</a></li>" for t, a in sections) + "</ul></nav>"]
    cols = ["experiment", "claim", "paper", "ours", "verdict", "why"]
    rows = [[s["experiment"], c["claim"], c["paper"], c["ours"], _holds(c["holds"]), c["explanation"]]
            for s in summaries for c in s.get("claims", [])]
    md += ["## Claims of the papers against our figures", ""] + _md_table(cols, rows) + [""]
    hb += ["<h2 id='claims'>Claims of the papers against our figures</h2>", _html_table(cols, rows, "claims")]
    run_cols = ["experiment", "paper", "status", "message", "wall time [s]"]
    status_rows = [[s["experiment"], s.get("paper", ""), s.get("status", ""), s.get("message", ""),
                    float(s.get("wall_time_s") or 0.0)] for s in summaries]
    md += ["## Runs", ""] + _md_table(run_cols, status_rows) + [""]
    hb += ["<h2 id='runs'>Runs</h2>", _html_table(run_cols, status_rows)]
    for s, (title, anchor) in zip(summaries, sections[2:]):
        name = s["experiment"]
        md += [f"## {title}", "", f"seed {s.get('seed')}, nanoctl {s.get('version')}, "
               f"configuration in `{name}/summary.json`.", ""]
        hb += [f"<h2 id='{anchor}'>{html.escape(title)}</h2>",
               f"<p>seed {s.get('seed')}, nanoctl {html.escape(str(s.get('version')))}, configuration in "
               f"<code>{html.escape(name)}/summary.json</code>.</p>"]
        for tab in s.get("tables", []):
            md += [f"### {tab['title']}", ""] + _md_table(tab["columns"], tab["rows"]) + [""]
            hb += [f"<h3>{html.escape(tab['title'])}</h3>", _html_table(tab["columns"], tab["rows"])]
        for fig in s.get("figures", []):
            rel = f"{name}/{fig['file']}"
            md += [f"![{fig['caption']}]({rel})", "", f"*{fig['caption']}*", ""]
            uri = _data_uri(out_root / rel)
            img = (f"<img src='{uri}' alt='{html.escape(fig['caption'])}' style='max-width:100%'>" if uri
                   else f"<p><em>(figure {html.escape(rel)} is missing)</em></p>")
            hb += [f"<figure>{img}<figcaption>{html.escape(fig['caption'])}</figcaption></figure>"]
        for note in s.get("notes", []):
            md += [f"- {_round_text(note)}"]
            hb += [f"<p>{html.escape(_round_text(note))}</p>"]
        devs = collect_deviations(experiment_modules(name)) if name.isidentifier() else []
        if devs:
            drows = [[f"{f}:{ln}", t] for f, ln, t in devs]
            md += ["", f"### Departures from the paper in the code {name} runs (`# Deviation:` comments)", ""]
            md += _md_table(["where", "deviation"], drows)
            hb += [f"<h3>Departures from the paper in the code {html.escape(name)} runs</h3>",
                   _html_table(["where", "deviation"], drows)]
        md += [""]
    md_path, html_path = out_root / "report.md", out_root / "report.html"
    md_path.write_text("\n".join(md) + "\n")
    style = ("<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:0 1em}"
             "table{border-collapse:collapse;margin:0.5em 0}"
             "td,th{border:1px solid #999;padding:3px 6px;font-size:13px;vertical-align:top}"
             "th{background:#eee}figure{margin:1em 0}figcaption{font-size:13px;color:#333}"
             ".summary{font-size:16px}nav ul{columns:2}</style>")
    html_path.write_text(f"<!doctype html><html><head><meta charset='utf-8'><title>nanoctl report</title>{style}"
                         f"</head><body>{''.join(hb)}</body></html>\n")
    return md_path, html_path

"""The reproduction report: one self-contained HTML page (figures embedded) and claims.json."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from .atomic import atomic_path

_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;width:100%}td,th{border:1px solid #ccc;padding:4px 8px;
font-size:14px;text-align:left}th{background:#f3f3f3}.pass{color:#176f2c;font-weight:600}
.fail{color:#b00020;font-weight:600}.erratum{color:#a15c00;font-weight:600}
img{max-width:520px;margin:4px;border:1px solid #eee}code{background:#f6f6f6;padding:1px 4px}
.figs{display:flex;flex-wrap:wrap}
"""


def _claims_rows(name, claims):
    return [{"experiment": name, **c} for c in claims]


def _img(path: Path, alt: str) -> str:
    kind = "gif" if path.suffix == ".gif" else "png"
    data = base64.b64encode(path.read_bytes()).decode()
    return f"<img alt='{html.escape(alt)}' src='data:image/{kind};base64,{data}'>"


def _counts(claims) -> dict:
    return {k: sum(c["status"] == k for c in claims) for k in ("pass", "fail", "erratum")}


def write_report(results, out_dir: Path, extra_figures=()) -> dict:
    """Write ``report.html`` and ``claims.json`` for ``[(scenario, summary, wall_s), ...]``
    (``extra_figures``: PNGs not tied to a run, e.g. Figs. 2.2-2.3). Returns the claim
    counts {"pass", "fail", "erratum"}."""
    out_dir = Path(out_dir)
    rows = [r for sc, s, _ in results for r in _claims_rows(sc.name, s["claims"])]
    counts = _counts(rows)
    with atomic_path(out_dir / "claims.json") as tmp:
        tmp.write_text(json.dumps({"counts": counts, "claims": rows}, indent=2))
    parts = [f"<h1>cooplift: thesis reproduction</h1><p>{len(results)} experiments, "
             f"{len(rows)} claims: <span class=pass>{counts['pass']} pass</span>, "
             f"<span class=erratum>{counts['erratum']} erratum</span>, "
             f"<span class=fail>{counts['fail']} fail</span>.</p>",
             "<table><tr><th>experiment</th><th>title</th><th>claims pass / erratum / fail</th>"
             "<th>simulated</th><th>wall (run, figures)</th></tr>"]
    for sc, s, wall in results:
        c = _counts(s["claims"])
        parts.append(f"<tr><td><a href='#{html.escape(sc.name)}'>{html.escape(sc.name)}</a></td>"
                     f"<td>{html.escape(sc.title)}</td><td>{c['pass']} / {c['erratum']} / "
                     f"{c['fail']}</td><td>{s['timing']['simulated_s']:.1f} s</td>"
                     f"<td>{wall:.1f} s</td></tr>")
    parts.append("</table>")
    parts.append(_convergence_table(results))
    if extra_figures:
        parts.append("<h2>Chapter 2: rotations</h2><div class=figs>"
                     + "".join(_img(Path(p), Path(p).stem) for p in extra_figures) + "</div>")
    for sc, s, wall in results:
        exp_dir = out_dir / sc.name.removeprefix("thesis/")
        t = s["timing"]
        parts.append(f"<h2 id='{html.escape(sc.name)}'>{html.escape(sc.name)}: "
                     f"{html.escape(sc.title)}</h2><p>{html.escape(sc.description)}</p>")
        if (exp_dir / "view.html").exists():
            parts.append(f"<p><a class=view href='{html.escape(exp_dir.name)}/view.html'>"
                         "3D viewer</a>: the run in 3D, with a time slider</p>")
        parts.append(f"<p>Status: {html.escape(s['status']['message'])}. "
                     f"{t['simulated_s']:.1f} s simulated in {t['wall_s']:.3f} s "
                     f"(compile/load {t['compile_s']:.2f} s, {t['steps']} steps); "
                     f"{wall:.1f} s with figures.</p>")
        parts.append("<table><tr><th>claim</th><th>thesis value</th><th>measured</th>"
                     "<th>tolerance</th><th>status</th></tr>")
        for c in s["claims"]:
            note = f"<br><small>{html.escape(c['erratum'])}</small>" if c.get("erratum") else ""
            parts.append(f"<tr><td>{html.escape(c['name'])}{note}</td><td>{c['expected']:.6g}"
                         f"</td><td>{c['measured']:.6g}</td><td>{c['tolerance']:.3g}</td>"
                         f"<td class={c['status']}>{c['status']}</td></tr>")
        parts.append("</table><details><summary>parameters</summary><pre>"
                     + html.escape(json.dumps(sc.model_dump(mode="json", exclude={"claims"}),
                                              indent=1))
                     + "</pre></details><div class=figs>")
        for number in sc.figures:
            for path in (exp_dir / f"fig-{number}.png", exp_dir / f"anim-{number}.gif"):
                if path.exists():
                    parts.append(_img(path, f"Fig. {number}"))
        parts.append("</div>")
    page = ("<!doctype html><html><head><meta charset=utf-8><title>cooplift reproduction"
            f"</title><style>{_CSS}</style></head><body>{''.join(parts)}</body></html>")
    with atomic_path(out_dir / "report.html") as tmp:
        tmp.write_text(page)
    return counts


def _convergence_table(results) -> str:
    """The slowest mode's predicted time constant beside the one fitted to the run
    (linear.convergence; docs/linear-analysis.md), with the reason where they differ."""
    fmt = lambda x: "-" if x is None else f"{x:.4g}"   # noqa: E731
    rows = []
    for sc, s, _ in results:
        c = s.get("linear")
        if c is None:
            continue
        rows.append(f"<tr><td>{html.escape(sc.name)}</td><td>{html.escape(c.get('mode', '-'))}"
                    f"</td><td>{fmt(c.get('predicted_tau_s'))}</td>"
                    f"<td>{fmt(c.get('measured_tau_s'))}</td>"
                    f"<td>{fmt(c.get('predicted_settling_1_s'))}</td>"
                    f"<td>{fmt(c.get('measured_settling_1_s'))}</td>"
                    f"<td>{html.escape(c.get('note', ''))}</td></tr>")
    if not rows:
        return ""
    return ("<h2>Predicted against measured convergence</h2><p>Slowest mode of the closed "
            "loop linearized at the equilibrium near each run's end; its time constant "
            "beside the decay fitted to the run's part in that mode (or, where the run "
            "hardly excites it, in the slowest mode it does), and the 1 % settling times "
            "(predicted: ln 100 tau; measured: of the run's distance to the equilibrium)."
            "</p><table>"
            "<tr><th>experiment</th><th>slowest mode</th><th>tau predicted (s)</th>"
            "<th>tau measured (s)</th><th>1 % predicted (s)</th><th>1 % measured (s)</th>"
            "<th>where they differ by more than 10 %</th></tr>" + "".join(rows) + "</table>")

"""Results tables in the layout of the thesis' tables, our numbers next to the thesis' own.

``evaluation table collision`` (Tables 5.7-5.9 and Fig. 5.5) and ``evaluation table ap``
(Tables 5.1-5.3) read the reports the other commands write and produce ``TABLE.md`` and
``TABLE.json``. The thesis' figures come from :mod:`grasplab_evaluation.thesis`; a row whose
method the thesis did not run shows "n/a" in the thesis columns.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from grasplab_core.errors import InputError

from grasplab_evaluation import thesis


def _load(path: str | Path, name: str) -> dict[str, Any]:
    p = Path(path)
    if p.is_dir():
        p = p / name
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{p}: cannot read the report ({e}); run the command that writes {name} first") from None


def _f(x: float | None, fmt: str = ".3f") -> str:
    return "n/a" if x is None else format(x, fmt)


def collision_tables(collision: str | Path, refine: str | Path | None = None) -> tuple[str, dict[str, Any]]:
    """Markdown and data of Tables 5.7-5.9 from an ``evaluation collision`` (and ``refine``) report.

    Args:
        collision: ``collision.json`` or its folder.
        refine: ``refine.json`` or its folder, or None.
    """
    rep = _load(collision, "collision.json")
    lines = ["## Table 5.7: classification on the held-out ACRONYM-FORK01-COL scenes", "",
             "| model | accuracy | precision (col./val.) | recall (col./val.) | thesis accuracy | thesis precision | thesis recall |",
             "|---|---|---|---|---|---|---|"]
    data: dict[str, Any] = {"table_5_7": {}, "fig_5_5": {}, "table_5_9": None}
    for name, m in rep.items():
        t = thesis.COLLISION_TABLE_5_7.get(name)
        if name == "mfcm":
            mf = thesis.MFCM_TABLE_5_8
            t_p = f"{mf['colliding']['precision']:.3f}/{mf['valid']['precision']:.3f} (T5.8)"
            t_r = f"{mf['colliding']['recall']:.3f}/{mf['valid']['recall']:.3f} (T5.8)"
            t_acc = "n/a"
        elif t:
            t_acc, t_p, t_r = f"{t['accuracy']:.3f}", f"{t['p_col']:.3f}/{t['p_val']:.3f}", f"{t['r_col']:.3f}/{t['r_val']:.3f}"
        else:
            t_acc = t_p = t_r = "n/a"
        c, v = m["colliding"], m["valid"]
        lines.append(f"| {name} | {m['accuracy']:.3f} | {c['precision']:.3f}/{v['precision']:.3f} | "
                     f"{c['recall']:.3f}/{v['recall']:.3f} | {t_acc} | {t_p} | {t_r} |")
        data["table_5_7"][name] = {"accuracy": m["accuracy"], "precision_colliding": c["precision"],
                                   "precision_valid": v["precision"], "recall_colliding": c["recall"],
                                   "recall_valid": v["recall"], "samples": m.get("samples"),
                                   "thesis": t if name != "mfcm" else thesis.MFCM_TABLE_5_8}
    lines += ["", "## Fig. 5.5: colliding-class precision at recall 0.750", "",
              "| model | precision @ recall 0.75 | @ 0.90 | AUROC | thesis @ 0.75 |", "|---|---|---|---|---|"]
    for name, m in rep.items():
        c = m["colliding"]
        th = thesis.PRECISION_AT_RECALL_0_75.get(name)
        lines.append(f"| {name} | {_f(c.get('precision_at_recall_0.75'))} | {_f(c.get('precision_at_recall_0.9'))} | "
                     f"{_f(m.get('auroc'))} | {_f(th)} |")
        data["fig_5_5"][name] = {"precision_at_recall_0.75": c.get("precision_at_recall_0.75"),
                                 "precision_at_recall_0.9": c.get("precision_at_recall_0.9"), "thesis": th}
    if refine is not None:
        r = _load(refine, "refine.json")
        t9 = thesis.REFINEMENT_TABLE_5_9
        lines += ["", "## Table 5.9: refinement of proposals classified colliding (re-checked on the full meshes)", "",
                  "The thesis' 54.8 / 96.7 / 51.5 % are shares of the *successful* refinements, not of the attempted "
                  "ones (and its 93.8 % successful does not match 34896 / 36808 = 94.8 %); both shares are given.", "",
                  "| | ours | % of attempted | % of successful | thesis | thesis % of attempted | thesis % of successful |",
                  "|---|---|---|---|---|---|---|"]
        for key, label in (("attempted", "attempted"), ("successful", "successful: total"),
                           ("non_colliding", "successful: non-colliding"), ("still_grasping", "successful: grasping"),
                           ("fully_valid", "valid")):
            ours = int(r[key])
            of_succ = "" if key == "attempted" else f"{ours / max(int(r['successful']), 1):.1%}"
            t_succ = "" if key == "attempted" else f"{t9[key] / t9['successful']:.1%}"
            lines.append(f"| {label} | {ours} | {ours / max(int(r['attempted']), 1):.1%} | {of_succ} | {t9[key]} | "
                         f"{t9[key] / t9['attempted']:.1%} | {t_succ} |")
        data["table_5_9"] = {"ours": {k: r[k] for k in ("attempted", "successful", "non_colliding", "still_grasping",
                                                         "fully_valid")}, "thesis": t9}
    return "\n".join(lines) + "\n", data


def ap_table(reports: dict[str, str | Path]) -> tuple[str, dict[str, Any]]:
    """Markdown and data of an AP table (Tables 5.1-5.3 layout) from ``evaluation ap`` reports.

    Args:
        reports: row name -> ``report.json`` (or its folder); a row may name several splits'
            reports as ``{"seen": p1, "novel": p2}``.
    """
    lines = ["## GraspNet-1Billion AP (Tables 5.1-5.3 layout)", "",
             "| model | seen | similar | novel | thesis seen | thesis similar | thesis novel |",
             "|---|---|---|---|---|---|---|"]
    data: dict[str, Any] = {}
    for name, src in reports.items():
        paths = src if isinstance(src, dict) else {None: src}
        row: dict[str, float] = {}
        for split_hint, p in paths.items():
            r = _load(p, "report.json")
            split = split_hint or (r.get("dataset") or {}).get("split")
            if split is None or "AP" not in r:
                raise InputError(f"{p}: not an `evaluation ap` report (no dataset split / 'AP')")
            row[split] = float(r["AP"])
        th = thesis.AP_TABLES.get(name, {})
        cells = [_f(row.get(s), ".2f") for s in ("seen", "similar", "novel")]
        tcells = [_f(th.get(s), ".2f") if th else "n/a" for s in ("seen", "similar", "novel")]
        lines.append(f"| {name} | " + " | ".join(cells + tcells) + " |")
        data[name] = {"ours": row, "thesis": th or None}
    for name, th in thesis.AP_TABLES.items():
        if name not in data:
            lines.append(f"| {name} (thesis only) | not run | not run | not run | "
                         + " | ".join(_f(th[s], ".2f") for s in ("seen", "similar", "novel")) + " |")
    return "\n".join(lines) + "\n", data


def write_table(md: str, data: dict[str, Any], out: str | Path) -> Path:
    """Write ``OUT.md`` and ``OUT.json`` atomically; returns the .md path."""
    from grasplab_evaluation.run import _atomic

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    md_path = out.with_suffix(".md")
    _atomic(md_path, md)
    _atomic(out.with_suffix(".json"), json.dumps(data, indent=2, default=float))
    return md_path

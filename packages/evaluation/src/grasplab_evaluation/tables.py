"""Results tables in the layout of the thesis' tables, our numbers next to the thesis' own.

``evaluation table collision`` (Tables 5.7-5.9 and Fig. 5.5) and ``evaluation table ap``
(Tables 5.1-5.3) read the reports the other commands write and produce ``TABLE.md`` and
``TABLE.json``. The thesis' figures come from :mod:`grasplab_evaluation.thesis`; a row whose
method the thesis did not run shows "n/a" in the thesis columns. Every table records what ours
are measured on (dataset, split, scenes, views, profile, steps, settings) and marks the thesis'
columns "not comparable", with the reasons, where the data or the settings differ.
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


def _json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def run_info(results: str | Path) -> dict[str, Any]:
    """What made a results file: its path and, when it sits in a ``models train`` run folder, the
    run's preset, steps, batch, training samples and data (from ``metrics.json`` / ``config.json``)."""
    p = Path(results).resolve()
    info: dict[str, Any] = {"results": str(p)}
    run = p if p.is_dir() else p.parent
    metrics, cfg = _json(run / "metrics.json"), _json(run / "config.json")
    if metrics is None or cfg is None:
        return info
    model_cfg = cfg["model"] if isinstance(cfg.get("model"), dict) else (cfg.get("config") or {})
    info.update(run=str(run), preset=metrics.get("preset", cfg.get("preset")), steps=metrics.get("steps", cfg.get("steps")),
                train_samples=metrics.get("train_samples"), data=cfg.get("data"), batch=model_cfg.get("batch"))
    if info["steps"] and info["batch"] and info["train_samples"]:
        info["epochs"] = info["steps"] * info["batch"] / info["train_samples"]
    return info


def _views_data(views: str | Path | None) -> dict[str, Any] | None:
    """Dataset identity of a views store: variant, library source, scenes, views."""
    if views is None:
        return None
    from grasplab_core.store import open_store

    try:
        st = open_store(views)
    except Exception as e:  # noqa: BLE001 - any unreadable store is one clear line
        raise InputError(f"--data {views}: cannot open the views store ({e})") from None
    out: dict[str, Any] = {"views_store": str(Path(views).resolve()), "views": st.n("views"),
                           "variant": st.header.get("variant")}
    sc = st.header.get("scenes_store")
    if sc:
        try:
            scenes = open_store(sc)
            out["scenes"] = scenes.n("scenes")
            lib = Path(scenes.header.get("library", ""))
            libh = open_store(lib / "library.zarr").header
            out["library_source"] = (libh.get("config") or {}).get("source")
        except Exception:  # noqa: BLE001 - identity is informative; a moved library leaves it unknown
            pass
    return out


def _is_acronym(data: dict[str, Any] | None) -> bool:
    return bool(data) and str(data.get("library_source") or "") == "acronym"


def _settings_line(**kw: Any) -> str:
    return ", ".join(f"{k} {v}" for k, v in kw.items() if v is not None)


def collision_tables(collision: str | Path, refine: str | Path | None = None, data: str | Path | None = None,
                     profile: str | None = None) -> tuple[str, dict[str, Any]]:
    """Markdown and data of Tables 5.7-5.9 from an ``evaluation collision`` (and ``refine``) report.

    Every table says what it is measured on (dataset, profile, each model's preset, steps and
    epochs) and marks the thesis' columns "not comparable" with the reasons when data or settings
    differ from the thesis' (:mod:`grasplab_evaluation.thesis`).

    Args:
        collision: ``collision.json`` or its folder.
        refine: ``refine.json`` or its folder, or None.
        data: the views store the samples come from (its identity is recorded), or None.
        profile: the recipe profile that made the reports (recorded), or None.
    """
    rep = _load(collision, "collision.json")
    ds = _views_data(data)
    t57 = thesis.COLLISION_TRAINING_5_7
    data_reason = None if _is_acronym(ds) else (
        "data: " + (f"{ds.get('variant')} scenes from the '{ds.get('library_source')}' library" if ds else "not recorded")
        + " (the thesis: ACRONYM-FORK01-COL, ShapeNetSem objects)")
    head = [f"Ours: {_settings_line(profile=profile) or 'profile not recorded'}; data "
            + (f"`{ds['views_store']}` ({ds.get('variant')}, library '{ds.get('library_source')}', "
               f"{ds.get('scenes', '?')} scenes, {ds['views']} views)" if ds else "not recorded (pass --data)")
            + f". Thesis: {thesis.SOURCES['COLLISION_TABLE_5_7']} on ACRONYM-FORK01-COL, models trained "
            f"about {t57['epochs']} epochs at batch {t57['batch']}; {thesis.SOURCES['MFCM_TABLE_5_8']} and "
            f"{thesis.SOURCES['PRECISION_AT_RECALL_0_75']} on 1.8M Contact-GraspNet proposals on GraspNet-1Billion.", ""]
    lines = ["## Table 5.7: classification on the held-out scenes", ""] + head + [
        "| model | preset / steps / epochs | accuracy | precision (col./val.) | recall (col./val.) | thesis accuracy | "
        "thesis precision | thesis recall | comparable with the thesis |",
        "|---|---|---|---|---|---|---|---|---|"]
    data_out: dict[str, Any] = {"dataset": ds, "profile": profile, "table_5_7": {}, "fig_5_5": {}, "table_5_9": None,
                                "thesis_sources": {k: thesis.SOURCES[k] for k in (
                                    "COLLISION_TABLE_5_7", "MFCM_TABLE_5_8", "PRECISION_AT_RECALL_0_75",
                                    "REFINEMENT_TABLE_5_9")}}
    reasons_of: dict[str, list[str]] = {}
    for name, m in rep.items():
        src = m.get("source") or {}
        t = thesis.COLLISION_TABLE_5_7.get(name)
        reasons = [data_reason] if data_reason else []
        if name == "mfcm":
            mf = thesis.MFCM_TABLE_5_8
            t_p = f"{mf['colliding']['precision']:.3f}/{mf['valid']['precision']:.3f} (T5.8)"
            t_r = f"{mf['colliding']['recall']:.3f}/{mf['valid']['recall']:.3f} (T5.8)"
            t_acc = "n/a"
            reasons = ["the thesis' MFCM figures are on GraspNet-1Billion proposals (Table 5.8)"]
        elif t:
            t_acc, t_p, t_r = f"{t['accuracy']:.3f}", f"{t['p_col']:.3f}/{t['p_val']:.3f}", f"{t['r_col']:.3f}/{t['r_val']:.3f}"
            ep = src.get("epochs")
            if ep is None:
                reasons.append("training length not recorded")
            elif ep < 0.9 * t57["epochs"]:
                reasons.append(f"trained {src['steps']} steps = {ep:.2g} epochs (the thesis: about {t57['epochs']})")
        else:
            t_acc = t_p = t_r = "n/a"
            reasons = []
        reasons_of[name] = reasons
        comp = "n/a (not in the thesis)" if t_acc == t_p == "n/a" else (
            "**not comparable**: " + "; ".join(reasons) if reasons else "yes")
        c, v = m["colliding"], m["valid"]
        run = (f"{src.get('preset')} / {src.get('steps')} / {src['epochs']:.2g}" if src.get("epochs") is not None
               else (f"{src.get('preset')} / {src.get('steps')} / ?" if src.get("preset") else "analytic"
                     if name in ("mfcm", "occlusion-aware") else "not recorded"))
        lines.append(f"| {name} | {run} | {m['accuracy']:.3f} | {c['precision']:.3f}/{v['precision']:.3f} | "
                     f"{c['recall']:.3f}/{v['recall']:.3f} | {t_acc} | {t_p} | {t_r} | {comp} |")
        data_out["table_5_7"][name] = {"accuracy": m["accuracy"], "precision_colliding": c["precision"],
                                       "precision_valid": v["precision"], "recall_colliding": c["recall"],
                                       "recall_valid": v["recall"], "samples": m.get("samples"), "source": src,
                                       "thesis": t if name != "mfcm" else thesis.MFCM_TABLE_5_8,
                                       "not_comparable": reasons if comp.startswith("**not") else []}
    lines += ["", "## Fig. 5.5: colliding-class (class 1) precision at recall 0.750", "",
              "| model | precision @ recall 0.75 | @ 0.90 | AUROC | thesis @ 0.75 | comparable with the thesis |",
              "|---|---|---|---|---|---|"]
    for name, m in rep.items():
        c = m["colliding"]
        th = thesis.PRECISION_AT_RECALL_0_75.get(name)
        reasons = reasons_of[name] if th is not None else []
        comp = "n/a" if th is None else ("**not comparable**: " + "; ".join(reasons) if reasons else "yes")
        lines.append(f"| {name} | {_f(c.get('precision_at_recall_0.75'))} | {_f(c.get('precision_at_recall_0.9'))} | "
                     f"{_f(m.get('auroc'))} | {_f(th)} | {comp} |")
        data_out["fig_5_5"][name] = {"precision_at_recall_0.75": c.get("precision_at_recall_0.75"),
                                     "precision_at_recall_0.9": c.get("precision_at_recall_0.9"), "thesis": th,
                                     "not_comparable": reasons}
    if refine is not None:
        r = _load(refine, "refine.json")
        t9, s9 = thesis.REFINEMENT_TABLE_5_9, thesis.REFINEMENT_SETTINGS_5_9
        st = r.get("settings") or {}
        reasons = ["proposals: held-out scene grasps of our data (the thesis: CGN-larger on Contact-GraspNet "
                   "predictions for 9 GraspNet-1Billion scenes)"]
        if not st:
            reasons.append("search settings not recorded")
        for key in ("search", "accept", "max_tries"):
            if st and st.get(key) != s9[key]:
                reasons.append(f"{key} {st.get(key)} (the thesis: {s9[key]})")
        lines += ["", "## Table 5.9: refinement of proposals classified colliding (re-checked on the full meshes)", "",
                  f"Ours: {_settings_line(model=st.get('preset'), steps=st.get('steps'), search=st.get('search'), accept=st.get('accept'), tries=st.get('max_tries')) or 'settings not recorded'}. "
                  f"Thesis ({thesis.SOURCES['REFINEMENT_TABLE_5_9']}, settings {thesis.SOURCES['REFINEMENT_SETTINGS_5_9']}): "
                  f"{s9['search']} search, accept below {s9['accept']}, {s9['max_tries']} tries. **Not comparable**: " + "; ".join(reasons) + ".", "",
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
        data_out["table_5_9"] = {"ours": {k: r[k] for k in ("attempted", "successful", "non_colliding", "still_grasping",
                                                             "fully_valid")}, "settings": st, "thesis": t9,
                                 "thesis_settings": s9, "not_comparable": reasons}
    return "\n".join(lines) + "\n", data_out


def _ap_info(report: dict[str, Any]) -> dict[str, Any]:
    """Dataset and settings of one ``evaluation ap`` report (prediction settings from the
    ``predict.json`` the predictions folder holds, training from the checkpoint's run folder)."""
    ident = report.get("dataset") or {}
    if "graspnet_root" in ident:
        ds = {"dataset": "GraspNet-1Billion", "camera": ident.get("camera"), "split": ident.get("split"),
              "scenes": len(ident.get("scenes") or []), "views": report.get("frames")}
    else:
        ds = {"dataset": f"embedded views store ({ident.get('variant')})", "store": ident.get("views"),
              "split": ident.get("split"), "views": report.get("frames"),
              "scenes": len(report.get("per_scene") or {}) or None}
    pred = _json(Path(str(report.get("predictions", ""))) / "predict.json") or {}
    settings = {k: pred.get(k) for k in ("model", "collision", "s_high", "s_low") if pred.get(k) is not None}
    settings["width"] = f"fixed {pred['opening']} m opening" if pred.get("opening") else (
        "decoded width" if pred else "not recorded")
    if pred.get("checkpoint"):
        ck = Path(pred["checkpoint"])
        info = run_info((ck if ck.is_dir() else ck.parent) / "metrics.json")
        settings.update({k: info.get(k) for k in ("preset", "steps", "batch") if info.get(k) is not None})
    return {**ds, "settings": settings}


def _ap_reasons(name: str, infos: list[dict[str, Any]]) -> list[str]:
    """Why a row's numbers are not comparable with the thesis' (empty: comparable)."""
    out = []
    if name.startswith("contact-graspnet"):
        b = thesis.TRAINING_CONTACT_GRASPNET
        budget, text = b["iterations"] * b["batch"], f"{b['iterations']} iterations at batch {b['batch']}"
    else:  # GraspNet: 18 epochs at batch 2 over the 25,600 training frames of one camera
        b = thesis.TRAINING_GRASPNET
        budget, text = b["epochs"] * 25600, f"{b['epochs']} epochs at batch {b['batch']}"
    for i in infos:
        if i["dataset"] != "GraspNet-1Billion":
            out.append("data: our embedded scenes, not GraspNet-1Billion")
        elif i.get("camera") != "kinect":
            out.append(f"camera {i.get('camera')} (the thesis' GraspNet + MFCM row matches Kinect)")
        s = i["settings"]
        if s.get("steps") is None:
            out.append("training length not recorded")
        elif s["steps"] * (s.get("batch") or 1) < 0.9 * budget:
            out.append(f"trained {s['steps']} steps (the thesis: {text})")
    return list(dict.fromkeys(out))


def ap_table(reports: dict[str, str | Path], profile: str | None = None) -> tuple[str, dict[str, Any]]:
    """Markdown and data of an AP table (Tables 5.1-5.3 layout) from ``evaluation ap`` reports.

    The table records each row's dataset (embedded views store or GraspNet-1Billion, split,
    scenes, views), its prediction settings (width convention, collision filter, thresholds) and
    training (preset, steps), and marks the thesis' columns "not comparable" with the reasons when
    they differ from the thesis' (GraspNet-1Billion test scenes, full training).

    Args:
        reports: row name -> ``report.json`` (or its folder); a row may name several splits'
            reports as ``{"seen": p1, "novel": p2}``.
        profile: the recipe profile that made the reports (recorded), or None.
    """
    rows_md, data_md = [], []
    data: dict[str, Any] = {"profile": profile, "thesis_data": thesis.AP_DATA,
                            "thesis_source": thesis.SOURCES["AP_TABLES"], "rows": {}}
    datasets = set()
    for name, src in reports.items():
        paths = src if isinstance(src, dict) else {None: src}
        row: dict[str, float] = {}
        infos = []
        for split_hint, p in paths.items():
            r = _load(p, "report.json")
            split = split_hint or (r.get("dataset") or {}).get("split")
            if split is None or "AP" not in r:
                raise InputError(f"{p}: not an `evaluation ap` report (no dataset split / 'AP')")
            row[split] = float(r["AP"])
            info = _ap_info(r)
            infos.append(info)
            datasets.add(info["dataset"])
            s = info["settings"]
            data_md.append(f"| {name} | {split} | {info['dataset']}" + (f" ({info['camera']})" if info.get("camera") else "")
                           + f" | {info.get('scenes') or '?'} | {info.get('views') or '?'} | {s.get('preset', '?')} | "
                           f"{s.get('steps', '?')} | {s['width']}; " + _settings_line(
                               collision=s.get("collision"), thresholds=f"{s['s_high']}/{s['s_low']}" if "s_high" in s
                               else None) + " |")
        th = thesis.AP_TABLES.get(name, {})
        reasons = _ap_reasons(name, infos) if th else []
        comp = "n/a (not in the thesis)" if not th else ("**not comparable**: " + "; ".join(reasons) if reasons else "yes")
        cells = [_f(row.get(s), ".2f") for s in ("seen", "similar", "novel")]
        tcells = [_f(th.get(s), ".2f") if th else "n/a" for s in ("seen", "similar", "novel")]
        rows_md.append(f"| {name} | " + " | ".join(cells + tcells) + f" | {comp} |")
        data["rows"][name] = {"ours": row, "data": infos, "thesis": th or None, "not_comparable": reasons}
    for name, th in thesis.AP_TABLES.items():
        if name not in data["rows"]:
            rows_md.append(f"| {name} (thesis only) | not run | not run | not run | "
                           + " | ".join(_f(th[s], ".2f") for s in ("seen", "similar", "novel")) + " | |")
    ours = ", ".join(sorted(datasets)) or "none"
    lines = [f"## AP under the GraspNet-1Billion protocol (Tables 5.1-5.3 layout): ours on {ours}", "",
             f"Ours: profile {profile or 'not recorded'}; data and settings of every row below. Thesis columns: "
             f"{thesis.AP_DATA['dataset']} test scenes {thesis.AP_DATA['scenes']}, camera {thesis.AP_DATA['camera']} "
             f"({thesis.SOURCES['AP_TABLES']}), fully trained models.", "",
             "| model | seen | similar | novel | thesis seen | thesis similar | thesis novel | comparable with the thesis |",
             "|---|---|---|---|---|---|---|---|", *rows_md, "",
             "### Data and settings of each row", "",
             "| model | split | dataset | scenes | views | preset | steps | width; settings |",
             "|---|---|---|---|---|---|---|---|", *data_md]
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

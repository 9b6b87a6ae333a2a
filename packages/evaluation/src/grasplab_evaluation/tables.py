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


def _scores_attr(path: Path, key: str) -> str | None:
    """An attribute of a ``collision_scores`` file (None when the file or the attribute is not there)."""
    if path.suffix != ".npz" or not path.is_file():
        return None
    from grasplab_core.artefacts import read_artefact

    try:
        v = read_artefact(path, "collision_scores", ()).attrs.get(key)
    except InputError:
        return None
    return None if v is None else str(v)


def run_info(results: str | Path) -> dict[str, Any]:
    """What made a results file: its path and, when it sits in a ``models train`` run folder, the
    run's preset, steps, batch, training samples and data (from ``metrics.json`` / ``config.json``)."""
    p = Path(results).resolve()
    info: dict[str, Any] = {"results": str(p)}
    run = p if p.is_dir() else p.parent
    ck = _scores_attr(p, "checkpoint")
    if ck:  # `models classify-predictions` names the run it scored with
        run = Path(ck) if Path(ck).is_dir() else Path(ck).parent
    metrics, cfg = _json(run / "metrics.json"), _json(run / "config.json")
    if metrics is None or cfg is None:
        return info
    model_cfg = cfg["model"] if isinstance(cfg.get("model"), dict) else (cfg.get("config") or {})
    info.update(run=str(run), preset=metrics.get("preset", cfg.get("preset")), steps=metrics.get("steps", cfg.get("steps")),
                train_samples=metrics.get("train_samples"), data=cfg.get("data"), batch=model_cfg.get("batch"))
    if info["steps"] and info["batch"] and info["train_samples"]:
        info["epochs"] = info["steps"] * info["batch"] / info["train_samples"]
    return info


def checkpoint_info(checkpoint: str | Path) -> dict[str, Any]:
    """Preset, steps and batch of the model a ``predict.json`` names: its ``models train`` run folder, or
    for a shipped checkpoint file (``checkpoints/NAME.pt``) the provenance in its JSON twin."""
    ck = Path(checkpoint)
    info = run_info((ck if ck.is_dir() else ck.parent) / "metrics.json")
    if "preset" not in info and ck.is_file():
        prov = _json(ck.with_suffix(".json")) or {}
        if prov.get("preset") and prov.get("steps"):
            info.update(preset=prov["preset"], steps=prov["steps"], shipped=str(ck))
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
    try:
        from grasplab_core.scenes import SceneReader

        scenes = SceneReader.of_views(views)
        out["scenes"] = len(scenes)
        out["library_source"] = (scenes.library_store.header.get("config") or {}).get("source")
    except Exception:  # noqa: BLE001 - identity is informative; a missing or changed input leaves it unknown
        pass
    return out


def _is_acronym(data: dict[str, Any] | None) -> bool:
    return bool(data) and str(data.get("library_source") or "") == "acronym"


def _settings_line(**kw: Any) -> str:
    return ", ".join(f"{k} {v}" for k, v in kw.items() if v is not None)


def _labels_data(labels: str | Path | None) -> dict[str, Any] | None:
    """What labelled predictions are: their source (views store or GraspNet-1Billion root), counts and the
    generator that made them (``predict.json`` of the prediction folder, the checkpoint's run)."""
    if labels is None:
        return None
    import numpy as np
    from grasplab_core.artefacts import read_artefact

    z = read_artefact(labels, "prediction_labels", ("label", "frame", "scene"))
    lab, frames, scenes = z["label"], z["frame"], z["scene"]
    src = z.attrs.get("source") or {}
    try:
        src = json.loads(src) if isinstance(src, str) else dict(src)  # a JSON string in files of before version 1
    except (ValueError, TypeError):
        raise InputError(f"--labels {labels}: its source attribute is damaged; write it with "
                         "`evaluation label-predictions`") from None
    out: dict[str, Any] = {"labels": str(Path(labels).resolve()), "predictions": int(len(lab)),
                           "colliding": int(lab.sum()), "frames": int(len(np.unique(frames))),
                           "scenes": int(len(np.unique(scenes)))}
    if "graspnet_root" in src:
        out["dataset"] = f"GraspNet-1Billion {src.get('split')} ({src.get('camera')})"
        out["graspnet"] = True
    else:
        out["dataset"] = f"embedded views store `{src.get('views')}` ({src.get('variant')}, split {src.get('split')})"
        out["graspnet"] = False
    pred = _json(Path(str(src.get("predictions", ""))) / "predict.json") or {}
    out["generator"] = {k: pred.get(k) for k in ("model", "s_high", "s_low", "n_grasps", "opening") if k in pred}
    if pred.get("checkpoint"):
        info = checkpoint_info(pred["checkpoint"])
        out["generator"].update({k: info.get(k) for k in ("preset", "steps", "batch") if info.get(k) is not None})
    return out


def _generator_reasons(ld: dict[str, Any] | None) -> list[str]:
    """Why predictions differ from the thesis' stage-2 proposals (empty: they do not)."""
    if ld is None:
        return ["predictions not recorded (pass --labels)"]
    out = [] if ld["graspnet"] else ["proposals on our embedded scenes (the thesis: GraspNet-1Billion test scenes)"]
    g, b = ld.get("generator") or {}, thesis.TRAINING_CONTACT_GRASPNET
    if g.get("model") not in (None, "contact-graspnet"):
        out.append(f"proposals of {g.get('model')} (the thesis: Contact-GraspNet)")
    if g.get("steps") is None:
        out.append("the generator's training not recorded")
    elif g["steps"] * (g.get("batch") or 1) < 0.9 * b["iterations"] * b["batch"]:
        out.append(f"the generator trained {g['steps']} steps (the thesis: {b['iterations']} iterations at batch {b['batch']})")
    return out


def _classifier_reasons(name: str, m: dict[str, Any], data_reason: str | None) -> list[str]:
    src = m.get("source") or {}
    if m.get("analytic") or name in ("mfcm", "occlusion-aware"):
        return []
    t57 = thesis.COLLISION_TRAINING_5_7
    out = [data_reason] if data_reason else []
    ep = src.get("epochs")
    if ep is None:
        out.append("training length not recorded")
    elif ep < 0.9 * t57["epochs"]:
        out.append(f"trained {src.get('steps')} steps = {ep:.2g} epochs (the thesis: about {t57['epochs']})")
    return out


def _run_cell(name: str, m: dict[str, Any]) -> str:
    src = m.get("source") or {}
    if src.get("epochs") is not None:
        return f"{src.get('preset')} / {src.get('steps')} / {src['epochs']:.2g}"
    if src.get("preset"):
        return f"{src.get('preset')} / {src.get('steps')} / ?"
    return "analytic" if m.get("analytic") or name in ("mfcm", "occlusion-aware") else "not recorded"


def _comp(has_thesis: bool, reasons: list[str]) -> str:
    if not has_thesis:
        return "n/a (not in the thesis)"
    return "**not comparable**: " + "; ".join(dict.fromkeys(reasons)) if reasons else "yes"


def _table_5_8(pred: dict[str, Any], ld: dict[str, Any] | None, data_reason: str | None,
               data_out: dict[str, Any]) -> list[str]:
    """Table 5.8 (every method, both classes), the weighted figures and Fig. 5.5 on the predictions."""
    p32, mf, w = thesis.PREDICTIONS_5_3_2, thesis.MFCM_TABLE_5_8, thesis.WEIGHTED_5_3_2
    gen = _generator_reasons(ld)
    what = (f"{ld['predictions']} predictions ({ld['colliding']} colliding on the meshes, "
            f"{ld['colliding'] / max(ld['predictions'], 1):.1%}) on {ld['frames']} frames of {ld['scenes']} scenes of "
            f"{ld['dataset']}; generator {_settings_line(**ld['generator']) or 'not recorded'}") if ld else \
        "predictions not recorded (pass --labels)"
    lines = ["", "## Table 5.8: collision classification of the predictions (ground truth: the full scene meshes)", "",
             f"Ours: {what}. Thesis ({thesis.SOURCES['MFCM_TABLE_5_8']}, {thesis.SOURCES['WEIGHTED_5_3_2']}): "
             f"{p32['predictions']} proposals of {p32['generator']} on {p32['scenes']}, {p32['colliding']} colliding "
             f"({p32['colliding'] / p32['predictions']:.1%}); the thesis classified them with MFCM and "
             f"{', '.join(p32['presets'])}.", "",
             "| method | preset / steps / epochs | threshold | actual | predicted colliding | predicted valid | support | "
             "precision | recall | weighted acc. | weighted F1 | thesis precision | thesis recall | thesis weighted acc. / F1 | "
             "comparable with the thesis |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    data_out["table_5_8"] = {}
    for name, m in pred.items():
        rows = [(name, m.get("threshold", 0.5), m)]
        rows += [(f"{name} @ {t}", float(t), mt) for t, mt in (m.get("at_threshold") or {}).items()]
        for label, thr, mt in rows:
            th = mf if name == "mfcm" and label == name else None
            tw = w.get("mfcm") if th else w.get(label if " @ " in label else f"{name} @ {thr:g}")
            reasons = list(gen) + _classifier_reasons(name, m, data_reason)
            c, v, cm = mt["colliding"], mt["valid"], mt["confusion"]
            for cls, key, pc, pv in (("colliding", "colliding", cm["tp_colliding"], cm["fn_colliding"]),
                                     ("valid", "valid", cm["fp_colliding"], cm["tn_colliding"])):
                tp_ = th[key] if th else (tw if (tw and key == "colliding") else None)
                t_prec = _f(tp_.get("precision")) if tp_ else "n/a"
                t_rec = _f(tp_.get("recall")) if tp_ else "n/a"
                t_w = f"{tw['weighted_accuracy']:.3f} / {tw['weighted_f1']:.3f}" if tw and cls == "colliding" else ""
                first = cls == "colliding"
                lead = [label, _run_cell(name, m)] if first else ["", ""]
                wa, wf = (f"{mt['weighted_accuracy']:.3f}", f"{mt['weighted_f1']:.3f}") if first else ("", "")
                comp = _comp(bool(th or tw), reasons) if first else ""
                lines.append(f"| {lead[0]} | {lead[1]} | {thr:g} | {cls} | {pc} | {pv} | {mt[key]['support']} | "
                             f"{mt[key]['precision']:.3f} | {mt[key]['recall']:.3f} | {wa} | {wf} | {t_prec} | {t_rec} | "
                             f"{t_w} | {comp} |")
            data_out["table_5_8"][label] = {
                "threshold": thr, "confusion": cm, "colliding": c, "valid": v, "accuracy": mt["accuracy"],
                "weighted_accuracy": mt["weighted_accuracy"], "weighted_f1": mt["weighted_f1"],
                "source": m.get("source"), "thesis": th or tw, "not_comparable": reasons if (th or tw) and reasons else []}
    lines += ["", "Weighted accuracy: the mean of the two classes' recalls; weighted F1: the support-weighted mean of "
              "their F1 (the definitions that reproduce the thesis' CGN figures from its precision, recall and "
              "supports; Table 5.8's counts give MFCM 0.678, the thesis quotes 0.668)."]
    lines += ["", "## Fig. 5.5: colliding-class (class 1) PR on the predictions", "",
              "Curves of both classes: `collision_pr_colliding.png` (Fig. 5.5) and `collision_pr.png` (Fig. 5.6) in the "
              "report folder.", "",
              "| model | precision @ recall 0.75 | recall @ precision 0.527 | colliding AP | AUROC | thesis precision @ 0.75 | "
              "thesis recall @ 0.527 | comparable with the thesis |", "|---|---|---|---|---|---|---|---|"]
    data_out["fig_5_5"] = {}
    for name, m in pred.items():
        c = m["colliding"]
        th_p, th_r = thesis.PRECISION_AT_RECALL_0_75.get(name), thesis.RECALL_AT_PRECISION_0_527.get(name)
        reasons = list(gen) + _classifier_reasons(name, m, data_reason)
        lines.append(f"| {name} | {_f(c.get('precision_at_recall_0.75'))} | {_f(c.get('recall_at_precision_0.527'))} | "
                     f"{_f(c.get('average_precision'))} | {_f(m.get('auroc'))} | {_f(th_p)} | {_f(th_r)} | "
                     f"{_comp(th_p is not None, reasons)} |")
        data_out["fig_5_5"][name] = {"precision_at_recall_0.75": c.get("precision_at_recall_0.75"),
                                     "recall_at_precision_0.527": c.get("recall_at_precision_0.527"),
                                     "precision_at_recall_0.9": c.get("precision_at_recall_0.9"),
                                     "thesis": th_p, "thesis_recall_at_precision_0.527": th_r,
                                     "on": "predictions", "not_comparable": reasons if th_p is not None else []}
    return lines


def collision_tables(collision: str | Path | None, refine: str | Path | None = None, data: str | Path | None = None,
                     profile: str | None = None, predictions: str | Path | None = None,
                     labels: str | Path | None = None,
                     refine_extra: dict[str, str | Path] | None = None) -> tuple[str, dict[str, Any]]:
    """Markdown and data of Tables 5.7-5.9 and Fig. 5.5.

    Every table says what it is measured on (dataset, profile, each model's preset, steps and
    epochs; for predictions their source, count and generator) and marks the thesis' columns "not
    comparable" with the reasons when data or settings differ from the thesis'
    (:mod:`grasplab_evaluation.thesis`).

    Args:
        collision: ``evaluation collision`` report (``collision.json`` or its folder) on the held-out
            COL samples: Table 5.7 (None: none).
        refine: ``refine.json`` or its folder, or None: Table 5.9.
        data: the views store the COL samples come from (its identity is recorded), or None.
        profile: the recipe profile that made the reports (recorded), or None.
        predictions: ``evaluation collision`` report on labelled predictions (stage 2): Table 5.8
            and Fig. 5.5; without it Fig. 5.5 is drawn from the COL samples (marked so).
        labels: the ``evaluation label-predictions`` file of those predictions (what they are).
        refine_extra: name -> ``refine.json`` of refinements with other settings (greedy search,
            other thresholds, other models), one labelled row each after Table 5.9.
    """
    rep = _load(collision, "collision.json") if collision is not None else {}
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
    lines = ["## Table 5.7: classification on the held-out scenes", ""] + head + (
        ["No held-out COL report given (`--collision`)."] if collision is None else [
            "| model | preset / steps / epochs | accuracy | precision (col./val.) | recall (col./val.) | thesis accuracy | "
            "thesis precision | thesis recall | comparable with the thesis |",
            "|---|---|---|---|---|---|---|---|---|"])
    data_out: dict[str, Any] = {"dataset": ds, "profile": profile, "table_5_7": {}, "fig_5_5": {}, "table_5_9": None,
                                "thesis_sources": {k: thesis.SOURCES[k] for k in (
                                    "COLLISION_TABLE_5_7", "MFCM_TABLE_5_8", "PRECISION_AT_RECALL_0_75",
                                    "REFINEMENT_TABLE_5_9", "WEIGHTED_5_3_2", "PREDICTIONS_5_3_2")}}
    reasons_of: dict[str, list[str]] = {}
    for name, m in rep.items():
        t = thesis.COLLISION_TABLE_5_7.get(name)
        if name == "mfcm":
            mf = thesis.MFCM_TABLE_5_8
            t_p = f"{mf['colliding']['precision']:.3f}/{mf['valid']['precision']:.3f} (T5.8)"
            t_r = f"{mf['colliding']['recall']:.3f}/{mf['valid']['recall']:.3f} (T5.8)"
            t_acc = "n/a"
            reasons = ["the thesis' MFCM figures are on GraspNet-1Billion proposals (Table 5.8)"]
        elif t:
            t_acc, t_p, t_r = f"{t['accuracy']:.3f}", f"{t['p_col']:.3f}/{t['p_val']:.3f}", f"{t['r_col']:.3f}/{t['r_val']:.3f}"
            reasons = _classifier_reasons(name, m, data_reason)
        else:
            t_acc = t_p = t_r = "n/a"
            reasons = []
        reasons_of[name] = reasons
        comp = "n/a (not in the thesis)" if t_acc == t_p == "n/a" else (
            "**not comparable**: " + "; ".join(reasons) if reasons else "yes")
        c, v = m["colliding"], m["valid"]
        lines.append(f"| {name} | {_run_cell(name, m)} | {m['accuracy']:.3f} | {c['precision']:.3f}/{v['precision']:.3f} | "
                     f"{c['recall']:.3f}/{v['recall']:.3f} | {t_acc} | {t_p} | {t_r} | {comp} |")
        data_out["table_5_7"][name] = {"accuracy": m["accuracy"], "precision_colliding": c["precision"],
                                       "precision_valid": v["precision"], "recall_colliding": c["recall"],
                                       "recall_valid": v["recall"], "samples": m.get("samples"), "source": m.get("source"),
                                       "thesis": t if name != "mfcm" else thesis.MFCM_TABLE_5_8,
                                       "not_comparable": reasons if comp.startswith("**not") else []}
    ld = _labels_data(labels)
    data_out["predictions"] = ld
    if predictions is not None:
        lines += _table_5_8(_load(predictions, "collision.json"), ld, data_reason, data_out)
    else:
        lines += ["", "## Fig. 5.5: colliding-class (class 1) precision at recall 0.750", "",
                  "On the held-out COL samples (no predictions given: the thesis' Fig. 5.5 is on predictions).", "",
                  "| model | precision @ recall 0.75 | @ 0.90 | AUROC | thesis @ 0.75 | comparable with the thesis |",
                  "|---|---|---|---|---|---|"]
        for name, m in rep.items():
            c = m["colliding"]
            th = thesis.PRECISION_AT_RECALL_0_75.get(name)
            reasons = (reasons_of[name] + ["on held-out COL samples, not on predictions"]) if th is not None else []
            comp = "n/a" if th is None else ("**not comparable**: " + "; ".join(reasons) if reasons else "yes")
            lines.append(f"| {name} | {_f(c.get('precision_at_recall_0.75'))} | {_f(c.get('precision_at_recall_0.9'))} | "
                         f"{_f(m.get('auroc'))} | {_f(th)} | {comp} |")
            data_out["fig_5_5"][name] = {"precision_at_recall_0.75": c.get("precision_at_recall_0.75"),
                                         "precision_at_recall_0.9": c.get("precision_at_recall_0.9"), "thesis": th,
                                         "on": "held-out COL samples", "not_comparable": reasons}
    if refine is not None:
        lines += _table_5_9(_load(refine, "refine.json"), ld, data_out)
    if refine_extra:
        lines += _refine_extra(refine_extra, data_out)
    return "\n".join(lines) + "\n", data_out


def _refine_extra(runs: dict[str, str | Path], data_out: dict[str, Any]) -> list[str]:
    """Refinements with other settings than the thesis': one labelled row each (counts and shares of attempted)."""
    lines = ["", "### Table 5.9, other settings (not the thesis')", "",
             "| run | model / search / threshold / accept / tries / pivot | attempted | successful | non-colliding | "
             "grasping | valid | valid % of attempted | classifier precision / recall |", "|---|---|---|---|---|---|---|---|---|"]
    data_out["table_5_9_extra"] = {}
    for name, path in runs.items():
        r = _load(path, "refine.json")
        st = r.get("settings") or {}
        cl = r.get("classification")
        how = " / ".join(str(st.get(k, "?")) for k in ("preset", "search", "threshold", "accept", "max_tries", "pivot"))
        lines.append(f"| {name} | {how} | {r['attempted']} | {r['successful']} | {r['non_colliding']} | "
                     f"{r['still_grasping']} | {r['fully_valid']} | {r['fully_valid'] / max(int(r['attempted']), 1):.1%} | "
                     + (f"{cl['precision']:.3f} / {cl['recall']:.3f}" if cl else "n/a") + " |")
        data_out["table_5_9_extra"][name] = {"ours": {k: r[k] for k in ("attempted", "successful", "non_colliding",
                                                                        "still_grasping", "fully_valid")},
                                             "settings": st, "classification": cl}
    return lines


def _table_5_9(r: dict[str, Any], ld: dict[str, Any] | None, data_out: dict[str, Any]) -> list[str]:
    t9, s9, sub = thesis.REFINEMENT_TABLE_5_9, thesis.REFINEMENT_SETTINGS_5_9, thesis.REFINEMENT_SUBSET_5_9
    st = r.get("settings") or {}
    if r.get("proposals_from") == "predictions":
        reasons = list(_generator_reasons(ld))
    else:
        reasons = ["proposals: held-out scene grasps of our data (the thesis: CGN-larger on Contact-GraspNet "
                   "predictions for 9 GraspNet-1Billion scenes)"]
    if not st:
        reasons.append("search settings not recorded")
    for key in ("search", "accept", "max_tries"):
        if st and st.get(key) != s9[key]:
            reasons.append(f"{key} {st.get(key)} (the thesis: {s9[key]})")
    if st and st.get("threshold", s9["accept"]) != s9["accept"]:
        reasons.append(f"classified colliding at {st.get('threshold')} (the thesis: {s9['accept']})")
    if st.get("preset") not in (None, "cgn-larger"):
        reasons.append(f"refined by {st.get('preset')} (the thesis: cgn-larger)")
    pivot = st.get("pivot")
    lines = ["", "## Table 5.9: refinement of proposals classified colliding (re-checked on the full meshes)", "",
             f"Ours: {_settings_line(model=st.get('preset'), steps=st.get('steps'), search=st.get('search'), threshold=st.get('threshold'), accept=st.get('accept'), tries=st.get('max_tries'), pivot=pivot, min_points=st.get('min_points')) or 'settings not recorded'}"
             + (f"; {r['classification']['proposals']} proposals" if r.get("classification") else "") + ". "
             f"Thesis ({thesis.SOURCES['REFINEMENT_TABLE_5_9']}, settings {thesis.SOURCES['REFINEMENT_SETTINGS_5_9']}): "
             f"{s9['search']} search, accept below {s9['accept']}, {s9['max_tries']} tries, rotation about the hand frame "
             f"(R P); {sub['predictions']} predictions of scenes {', '.join(map(str, sub['scenes']))}, {sub['colliding']} "
             "colliding. " + ("**Not comparable**: " + "; ".join(reasons) + "." if reasons else "Comparable."), ""]
    if pivot == "centre":
        lines += ["Our perturbation turns the hand about the point between its pads (the thesis: about the hand base, "
                  "R P; `models refine --pivot hand`).", ""]
    cl = r.get("classification")
    if cl:
        lines += ["| classification results (class 1, colliding) | ours | thesis |", "|---|---|---|",
                  f"| precision | {cl['precision']:.3f} | {t9['classifier_precision']:.3f} |",
                  f"| recall | {cl['recall']:.3f} | {t9['classifier_recall']:.3f} |",
                  f"| support | {cl['support']} | {sub['colliding']} |", ""]
    lines += ["The thesis' 54.8 / 96.7 / 51.5 % are shares of the *successful* refinements, not of the attempted "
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
                                                         "fully_valid")}, "classification": cl, "settings": st,
                             "proposals_from": r.get("proposals_from", "held-out COL samples"), "thesis": t9,
                             "thesis_settings": s9, "thesis_subset": sub, "not_comparable": reasons}
    return lines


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
    o = pred.get("opening")
    settings["opening"] = ("not recorded" if not pred else "predicted opening, min(w + 0.005, 0.08)" if o == "predicted"
                           else f"fixed {o} m opening" if isinstance(o, int | float) and not isinstance(o, bool)
                           else "predicted contact width" if o == "contact" else "decoded opening")
    if pred.get("checkpoint"):
        info = checkpoint_info(pred["checkpoint"])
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
    scenes, views), its prediction settings (gripper opening convention, collision filter, thresholds) and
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
                           f"{s.get('steps', '?')} | {s['opening']}; " + _settings_line(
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
             "| model | split | dataset | scenes | views | preset | steps | opening; settings |",
             "|---|---|---|---|---|---|---|---|", *data_md]
    return "\n".join(lines) + "\n", data


def write_table(md: str, data: dict[str, Any], out: str | Path) -> Path:
    """Write ``OUT.md`` and ``OUT.json`` atomically; returns the .md path."""
    from grasplab_core.files import atomic_write_text

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    md_path = out.with_suffix(".md")
    atomic_write_text(md_path, md)
    atomic_write_text(out.with_suffix(".json"), json.dumps(data, indent=2, default=float))
    return md_path

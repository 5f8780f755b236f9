"""Readable tables of training metrics."""

from __future__ import annotations

import math


def _pct(value) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.2f}"


def format_step_table(metrics: dict, split: str = "val") -> str:
    """One row per step: new classes, images, mIoU base / novel / all / all+bg, relative degradation."""
    header = f"{'step':>4}  {'new classes':<34}{'images':>7}{'base':>8}{'novel':>8}{'all':>8}{'all+bg':>8}{'rel.degr.':>11}"
    rows = [f"mIoU (%) on the {split} split", header]
    for key in sorted(metrics["steps"], key=int):
        entry = metrics["steps"][key]
        m = entry.get(split, {})
        names = " ".join(entry.get("new_classes", []))
        names = names if len(names) <= 32 else names[:29] + "..."
        degradation = m.get("relative_degradation")
        degr = "-" if degradation is None else f"{100 * degradation:.1f} %"
        rows.append(f"{key:>4}  {names:<34}{entry.get('train_images', 0):>7}{_pct(m.get('miou_base')):>8}"
                    f"{_pct(m.get('miou_novel')):>8}{_pct(m.get('miou_all')):>8}{_pct(m.get('miou_all_bg')):>8}{degr:>11}")
    return "\n".join(rows)


def format_class_table(metrics: dict) -> str:
    """Per-class IoU of one evaluation, then the group means."""
    width = max([len(n) for n in metrics["iou"]] + [5]) + 2
    rows = [f"{'class':<{width}}{'IoU %':>8}"]
    rows += [f"{name:<{width}}{_pct(value):>8}" for name, value in metrics["iou"].items()]
    rows.append("")
    rows += [f"{label:<{width}}{_pct(metrics[key]):>8}" for label, key in
             (("mIoU base", "miou_base"), ("mIoU novel", "miou_novel"), ("mIoU all", "miou_all"), ("mIoU all+bg", "miou_all_bg"))]
    return "\n".join(rows)

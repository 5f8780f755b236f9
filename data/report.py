"""Human-readable tables of the dataset report."""

from __future__ import annotations


def format_stats(report: dict) -> str:
    """Class table (share %, images per split) followed by the colour-probe summary."""
    splits = list(report["splits"])
    names = sorted({n for s in splits for n in report["splits"][s]["classes"]},
                   key=lambda n: -report["splits"][splits[0]]["classes"].get(n, {"pixels": 0})["pixels"])
    width = max(len(n) for n in names) + 2
    head = f"{'class':<{width}}" + "".join(f"{s + ' px %':>12}{s + ' imgs':>11}" for s in splits)
    lines = [f"{report['dataset']} dataset at {report['root']}: " + ", ".join(f"{report['splits'][s]['images']} {s} images" for s in splits), "", head]
    for name in names:
        row = f"{name:<{width}}"
        for s in splits:
            c = report["splits"][s]["classes"].get(name)
            row += f"{100 * c['share']:>12.2f}{c['images']:>11d}" if c else f"{'-':>12}{'-':>11}"
        lines.append(row)
    probe = report["colour_probe"]
    lines += [
        "",
        f"colour-only classifier (fit on {probe['images']['train']} train, scored on {probe['images']['val']} val images):",
        f"  leaf   mIoU {100 * probe['leaf']['miou']:6.2f} %  ({len(probe['leaf']['iou'])} classes)",
        f"  parent mIoU {100 * probe['parent']['miou']:6.2f} %  ({len(probe['parent']['iou'])} categories)",
    ]
    return "\n".join(lines)

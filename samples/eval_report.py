#!/usr/bin/env python3
"""Turns `umf eval --json` reports and training loss logs into what a person
reads: Markdown tables (for docs/RESULTS.md) and PNG plots.

  eval_report.py markdown REPORT.json [REPORT.json ...] [--tables text_pair,physics]
      One Markdown table per table name; the rows of all reports in order,
      a Ground Truth row only once.
  eval_report.py plot-groups REPORT.json [REPORT.json ...] --out groups.png
      The group-scene figures against the agent index (real motion and each
      report's model): does error accumulate with every further agent?
  eval_report.py plot-curves RUN_DIR [RUN_DIR ...] --out curves.png
      Training curves from the loss_<stage>.csv files of training runs.

Exit codes: 0 done, 2 bad arguments, 3 unreadable or malformed input.
"""
import argparse
import csv
import json
import math
import pathlib
import sys


class InputError(Exception):
    pass


def load_report(path):
    try:
        report = json.loads(pathlib.Path(path).read_text())
        if not isinstance(report.get("tables"), list):
            raise InputError(f"{path}: not a umf eval report (no 'tables' list)")
        return report
    except (OSError, json.JSONDecodeError) as e:
        raise InputError(f"{path}: {e}")


def cell(value):
    if value is None:
        return "-"
    mean, half = value["mean"], value["half_width"]
    digits = 1 if abs(mean) >= 100 else 3
    text = f"{mean:.{digits}f}"
    return text + (f" ± {half:.{digits}f}" if half > 0 else "")


def markdown(reports, only):
    by_name = {}
    for report in reports:
        label = model_label(report)
        for table in report["tables"]:
            if only and table["name"] not in only:
                continue
            entry = by_name.setdefault(table["name"], {"title": table["title"], "columns": table["columns"], "rows": []})
            for row in table["rows"]:
                if row["label"].startswith("Ground Truth") and any(r["label"] == row["label"] for r in entry["rows"]):
                    continue
                if table["name"] == "groups" and len(reports) > 1:
                    row = dict(row, label=f"{label}, {row['label']}")
                entry["rows"].append(row)
    out = []
    for name, t in by_name.items():
        out.append(f"**{t['title']}**\n")
        out.append("| | " + " | ".join(t["columns"]) + " |")
        out.append("|---" * (len(t["columns"]) + 1) + "|")
        for row in t["rows"]:
            out.append(f"| {row['label']} | " + " | ".join(cell(row["values"].get(c)) for c in t["columns"]) + " |")
        out.append("")
    return "\n".join(out)


def model_label(report):
    """The model's row label: the first row that is not ground truth."""
    for t in report["tables"]:
        for r in t["rows"]:
            if not r["label"].startswith("Ground Truth") and t["name"] != "groups":
                # Physics rows end in ", one person" or ", two people"; labels may hold commas of their own.
                return r["label"].removesuffix(", one person").removesuffix(", two people")
    return report.get("facts", {}).get("model", "model")


def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def group_table(report, path):
    for table in report["tables"]:
        if table["name"] == "groups":
            return table
    raise InputError(f"{path}: the report has no group table (run umf eval with the groups set)")


def plot_groups(paths, out):
    plt = pyplot()
    panels = [("distance to nearest real", "evaluator distance to the nearest real agent"),
              ("spacing (m)", "spacing to the nearest other agent (m)"),
              ("overlap with earlier (cm)", "overlap with earlier agents (cm)"),
              ("foot sliding (cm/frame)", "foot sliding (cm per contact frame)")]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    real_drawn = False
    for path in paths:
        report = load_report(path)
        table = group_table(report, path)
        label = model_label(report)
        agents = [int(r["label"].split()[-1]) for r in table["rows"]]
        for ax, (key, title) in zip(axes.flat, panels):
            gen = f"generated: {key}"
            values = [r["values"].get(gen) for r in table["rows"]]
            ys = [v["mean"] if v else math.nan for v in values]
            errs = [v["half_width"] if v else 0.0 for v in values]
            ax.errorbar(agents, ys, yerr=errs, marker="o", capsize=3, label=label)
            real = f"real: {key}"
            if not real_drawn and real in table["columns"]:
                ax.plot(agents, [r["values"][real]["mean"] for r in table["rows"]], "k--", marker="s", label="real motion")
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("agent index")
            ax.set_xticks(agents)
            ax.grid(alpha=0.3)
        real_drawn = True
    axes.flat[0].legend(fontsize=8)
    fig.suptitle("Group scenes (3-10 people, never trained on): figures by agent index")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def read_log(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise InputError(f"{path}: empty loss log")
    return rows


def smooth(values, window):
    out, total = [], 0.0
    for i, v in enumerate(values):
        total += v
        if i >= window:
            total -= values[i - window]
        out.append(total / min(i + 1, window))
    return out


def plot_curves(dirs, out):
    plt = pyplot()
    logs = []
    for d in dirs:
        found = sorted(pathlib.Path(d).glob("loss_*.csv"))
        if not found:
            raise InputError(f"{d}: no loss_<stage>.csv files")
        logs += [(pathlib.Path(d).name, p) for p in found]
    columns = {"vae": ["total", "reconstruction"], "pflow": ["total"], "sflow": ["transformation", "reconstruction"],
               "evaluator": ["loss"]}
    stages = sorted({p.stem[5:] for _, p in logs}, key=lambda s: list(columns).index(s) if s in columns else 99)
    fig, axes = plt.subplots(1, len(stages), figsize=(4.2 * len(stages), 3.8), squeeze=False)
    for ax, stage in zip(axes[0], stages):
        for run, path in logs:
            if path.stem[5:] != stage:
                continue
            rows = read_log(path)
            steps = [int(r["step"]) for r in rows]
            for col in columns.get(stage, ["total"]):
                if col not in rows[0]:
                    continue
                ys = [float(r[col]) for r in rows]
                window = max(1, len(ys) // 40)
                ax.plot(steps, smooth(ys, window), label=f"{run} {col}" if len(dirs) > 1 else col)
        ax.set_yscale("log")
        ax.set_title(f"{stage} loss (moving average)", fontsize=10)
        ax.set_xlabel("step")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    md = sub.add_parser("markdown")
    md.add_argument("reports", nargs="+")
    md.add_argument("--tables", default="", help="comma list of table names (default: all)")
    pg = sub.add_parser("plot-groups")
    pg.add_argument("reports", nargs="+")
    pg.add_argument("--out", required=True)
    pc = sub.add_parser("plot-curves")
    pc.add_argument("runs", nargs="+")
    pc.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    try:
        if args.command == "markdown":
            only = [t for t in args.tables.split(",") if t]
            print(markdown([load_report(p) for p in args.reports], only))
        elif args.command == "plot-groups":
            plot_groups(args.reports, args.out)
        else:
            plot_curves(args.runs, args.out)
    except InputError as e:
        print(f"eval_report: {e}", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

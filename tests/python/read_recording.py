"""Reads a `sim run --rerun` recording with rerun's Python SDK, as the README shows, and checks it
against docs/outputs.md's table of the recording and the run's timeseries.csv.

    python read_recording.py RUN.rrd TIMESERIES.csv OUTPUTS.md

Every documented entity must be there with its lines, and at every recorded row each line must
equal its timeseries.csv column at the same tick, times the documented factor. The recording holds
the f64 values; timeseries.csv writes them with fixed decimals (1 nm for positions, 1 uN for
forces, docs/outputs.md), so a cell is the value rounded to its last decimal: the tolerance is half
of that decimal, times the factor, and 1e-12 of the value for the f64 arithmetic. Exit status 0
when everything agrees; 1 with the disagreements printed otherwise.
"""

import re
import sys

import numpy as np
import pandas as pd
import rerun as rr

# The f64 arithmetic's share of the tolerance, relative to the value (see above).
RELATIVE_TOLERANCE = 1e-12
# Recorded times are whole nanoseconds of the tick's time: within half a nanosecond.
TIME_TOLERANCE_S = 0.6e-9


def documented_entities(outputs_md):
    """(entity, [columns], factor) from the `<!-- recording -->` table, i expanded to 1..6."""
    text = open(outputs_md, encoding="utf-8").read()
    table = re.search(r"<!-- recording -->\n(.*?)<!-- /recording -->", text, re.S)
    if table is None:
        sys.exit(f"{outputs_md}: no <!-- recording --> table")
    rows = [line for line in table.group(1).splitlines() if line.startswith("| `")]
    out = []
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        entity = re.match(r"`([^`]+)`", cells[0]).group(1)
        columns = re.findall(r"`([^`]+)`", cells[2])
        factor = float(cells[3])
        sliders = range(1, 7) if "(i = 1..6)" in cells[0] else [None]
        for i in sliders:
            sub = (lambda s: re.sub(r"_i(?=[_/])", f"_{i}", s)) if i else (lambda s: s)
            out.append((sub(entity), [sub(c) for c in columns], factor))
    if not out:
        sys.exit(f"{outputs_md}: the recording table has no rows")
    return out


def main():
    rrd, timeseries_csv, outputs_md = sys.argv[1:4]
    entities = documented_entities(outputs_md)
    with rr.server.Server(host="127.0.0.1", datasets={"run": [rrd]}) as server:
        dataset = server.client().get_dataset("run")
        df = dataset.filter_contents(["/run/series/**"]).reader(index="sim_time").to_pandas()
    ts = pd.read_csv(timeseries_csv)
    # Half of each cell's last decimal: what writing it with fixed decimals may have rounded off.
    text = pd.read_csv(timeseries_csv, dtype=str, keep_default_na=False)
    rounding = {
        c: text[c].str.partition(".")[2].str.len().map(lambda d: 0.5 * 10.0**-d)
        for c in text.columns
    }
    t_rec = df["sim_time"].dt.total_seconds().to_numpy()
    t_csv = ts["time_s"].to_numpy()
    nearest = np.clip(np.searchsorted(t_csv, t_rec), 1, len(t_csv) - 1)
    nearest = np.where(
        np.abs(t_csv[nearest - 1] - t_rec) < np.abs(t_csv[nearest] - t_rec), nearest - 1, nearest
    )
    problems = []
    worst_dt = float(np.max(np.abs(t_csv[nearest] - t_rec))) if len(t_rec) else 0.0
    if worst_dt > TIME_TOLERANCE_S:
        problems.append(f"a recorded time is {worst_dt:.3g} s from every tick of timeseries.csv")
    checked = 0
    for entity, columns, factor in entities:
        name = f"/run/series/{entity}:Scalars:scalars"
        if name not in df.columns:
            problems.append(f"{entity}: not in the recording")
            continue
        values = df[name].dropna()
        for row, recorded in values.items():
            if len(recorded) != len(columns):
                problems.append(f"{entity}: {len(recorded)} lines, documented {len(columns)}")
                break
            for line, column in enumerate(columns):
                expected = ts[column].iloc[nearest[row]] * factor
                bound = rounding[column].iloc[nearest[row]] * factor
                got = recorded[line]
                agree = abs(got - expected) <= bound + RELATIVE_TOLERANCE * abs(expected)
                if not agree and not (np.isnan(got) and np.isnan(expected)):
                    problems.append(
                        f"{entity} line {line + 1} at t = {t_rec[row]:.6f} s: {got!r}, "
                        f"timeseries.csv's {column} x {factor:g} = {expected!r}"
                    )
                    break
            checked += 1
        if len(values) == 0:
            problems.append(f"{entity}: no rows")
    for p in problems[:20]:
        print(p)
    if problems:
        sys.exit(1)
    print(f"{len(entities)} entities, {checked} recorded rows in all, each as documented ({len(ts)} ticks)")


if __name__ == "__main__":
    main()

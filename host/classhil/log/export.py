"""`classhil export RUN --format csv|parquet`: the telemetry log as one table."""
from pathlib import Path

from .reader import read_states


def export_run(run, fmt="csv", out=None):
    cols, _ = read_states(run)
    if len(cols["time_s"]) == 0:
        raise ValueError(f"{run}: the telemetry log holds no STATE frames")
    run_dir = Path(run) if Path(run).is_dir() else Path(run).parent
    out = Path(out) if out else run_dir / f"telemetry.{fmt}"
    if fmt == "csv":
        import numpy as np
        names = list(cols)
        table = np.column_stack([cols[n] for n in names])
        np.savetxt(out, table, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    elif fmt == "parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as e:
            raise ValueError("parquet export needs pyarrow (pip install 'classhil[parquet]')") from e
        pq.write_table(pa.table(cols), out)
    else:
        raise ValueError(f"--format {fmt!r}: csv or parquet")
    return out

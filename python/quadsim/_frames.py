"""pandas frames of results (imported only by ``to_pandas``)."""


def run_frame(result):
    """A ``RunResult`` as a DataFrame: ``t``, the states, the inputs; units in ``df.attrs``."""
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_pandas() needs pandas: pip install pandas") from e
    data = {"t": result.t}
    units = {"t": "s"}
    for j, (name, unit) in enumerate(zip(result.columns, result.units)):
        data[name] = result.x[:, j]
        units[name] = unit
    for j, (name, unit) in enumerate(zip(result.input_columns, result.input_units)):
        data[name] = result.u[:, j]
        units[name] = unit
    df = pd.DataFrame(data)
    df.attrs["units"] = units
    df.attrs["name"] = result.name
    df.attrs["method"] = result.method
    return df

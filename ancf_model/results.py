"""Results as structured numpy arrays with named fields, and their CSV round trip."""
import numpy as np


def structured(names, rows):
    """A structured array with float fields ``names`` from a sequence of rows."""
    dtype = [(n, "f8") for n in names]
    data = np.zeros(len(rows), dtype=dtype)
    for i, row in enumerate(rows):
        data[i] = tuple(row)
    return data


def write_csv(path, result):
    """Write a structured array as CSV with a header of its field names (full double precision)."""
    names = result.dtype.names
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for row in result:
            f.write(",".join(repr(float(x)) for x in row) + "\n")


def read_csv(path):
    """Read a CSV written by ``write_csv`` back into a structured array."""
    data = np.genfromtxt(path, delimiter=",", names=True, dtype=float)
    return np.atleast_1d(data)

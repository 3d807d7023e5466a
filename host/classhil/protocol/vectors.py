"""Golden vectors (protocol/vectors/*.json): loading, and NaN-aware comparison of messages."""
import json
import math
from pathlib import Path

from .codec import MESSAGES

VECTOR_DIR = Path(__file__).resolve().parents[3] / "protocol" / "vectors"
SPECIAL = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


def from_json(v):
    if isinstance(v, list):
        return [from_json(x) for x in v]
    if isinstance(v, str) and v in SPECIAL:
        return SPECIAL[v]
    return v


def load_vectors(directory=VECTOR_DIR):
    """Every vector, sorted by file name; each dict also gets "path" (the file name)."""
    out = []
    for p in sorted(Path(directory).glob("*.json")):
        d = json.loads(p.read_text())
        d["path"] = p.name
        out.append(d)
    return out


def same(a, b):
    """Equality that treats NaN as equal to NaN and tells -0.0 from 0.0."""
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return a == b and math.copysign(1, a) == math.copysign(1, b)
    return a == b


def vector_message(vec):
    """The message object a vector describes."""
    fields = {k: from_json(v) for k, v in vec["fields"].items()}
    return MESSAGES[vec["message"]](**fields)

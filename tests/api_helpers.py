"""What the HTTP tests of the math endpoints share: hypothesis strategies for the
JSON the API takes (lists, as a client sends them) and a POST that must succeed."""

from __future__ import annotations

import math

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

#: Fewer examples than the quat_core tests: each one is a whole HTTP request.
FUZZ = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

# Rounded to 1e-9: a component like 1e-277 squares to 0 and makes quat_core's exact
# "no vector part" test disagree with the components (reported; not what these tests are about).
comp = st.floats(-3, 3, allow_nan=False, allow_infinity=False).map(lambda x: round(x, 9))
#: Any quaternion not too close to zero (|q|^2 > 0.01), as a JSON list.
any_quat = st.lists(comp, min_size=4, max_size=4).filter(lambda q: sum(c * c for c in q) > 0.01)
#: Unit quaternions, as JSON lists.
unit_quat = any_quat.map(lambda q: [c / math.sqrt(sum(x * x for x in q)) for c in q])
vec3 = st.lists(comp, min_size=3, max_size=3)


def post(api, path, body):
    """The ``result`` of ``POST /api/v1<path>``, which must answer 200."""
    r = api.post("/api/v1" + path, json=body)
    assert r.status_code == 200, r.text
    return r.json()["result"]

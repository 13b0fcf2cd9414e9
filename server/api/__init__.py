"""The REST API v1 (``/api/v1``, see ../shared/API.md and docs/api.md).

One router per part of the contract; each route parses with the pydantic
models of ``models.py``, calls ``quat_core`` and shapes the reply. ``_ops``
registers every POST operation once, for HTTP and ``/batch`` alike.
"""

from fastapi import APIRouter

from . import batch, grade, keyframes, motion, quat, rbt, scene

router = APIRouter()
for _part in (quat, rbt, motion, scene, keyframes, grade, batch):
    router.include_router(_part.router)

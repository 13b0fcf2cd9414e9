"""The REST API v1 (``/api/v1``, see ../shared/API.md and docs/api.md).

Every POST operation is an ``_ops.Op`` (a handler with its request and reply
models) defined in the module of its part of the contract; :data:`OPERATIONS`
below is the one list that makes them the API's, in the order ``/docs`` shows
them. ``pipeline.py`` serves each one the same way over HTTP and in ``/batch``.
The other routes (grading, ``/batch`` itself, GET ``/scene/default``,
``/version``) are ordinary FastAPI routes of their modules' routers.
"""

from fastapi import APIRouter

from . import keyframes, motion, quat, rbt, scene
from ._ops import register
from .pipeline import add_routes

OPERATIONS = [
    quat.multiply, quat.inverse, quat.conjugate, quat.norm, quat.normalize, quat.apply,
    quat.make_rotation, quat.from_axis_angle, quat.to_axis_angle, quat.to_matrix, quat.from_matrix,
    quat.cn, quat.pow, quat.slerp, quat.lerp, quat.blend,
    rbt.multiply, rbt.inverse, rbt.apply, rbt.to_matrix, rbt.from_matrix, rbt.mixed_frame,
    rbt.do_m_to_o_wrt_a, rbt.interpolate, rbt.catmull_rom,
    motion.interpolate, motion.arcball, motion.motion,
    scene.drag, scene.key,
    keyframes.sample,
]
register(OPERATIONS)

# Imported after register(): grading and /batch read the registered operations.
from . import batch, grade  # noqa: E402

router = APIRouter()
add_routes(router, OPERATIONS)
for _part in (scene, keyframes, grade, batch):
    router.include_router(_part.router)

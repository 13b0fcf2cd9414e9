"""GET /scene/default, POST /scene/drag and /scene/key: "Hello World 3D" as a state machine.

The scene state is the one versioned JSON object the page, its URL and the
WebSocket carry too; ``quat_core.scene`` holds the rules (which mode a drag
uses, what each key does), these routes only parse and shape.
"""

from __future__ import annotations

from typing import Literal, Optional

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field

from quat_core import scene as S

from ._ops import operation
from .models import Body, Flag, Num, Pixel, Rbt, RbtOut, Viewport, ex

TAG = "scene"
router = APIRouter(prefix="/scene", tags=[TAG])  # GET /scene/default; the POSTs are operations

Frame = Literal["sky", "cube1", "cube2"]


class State(BaseModel):
    """The scene state: three world frames and the interaction modes."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [S.state_to_dict(S.default_state())]})
    version: Literal[1]
    sky: Rbt
    cube1: Rbt
    cube2: Rbt
    eye: Frame = Field(description="the frame we look from")
    object: Frame = Field(description="the frame a drag moves")
    sky_frame: Literal["world-sky", "sky-sky"] = Field(description="the sky camera's auxiliary frame")
    arcball: Flag = True

    def to_core(self) -> S.SceneState:
        return S.state_from_dict(self.model_dump())


class StateOut(BaseModel):
    version: int
    sky: RbtOut
    cube1: RbtOut
    cube2: RbtOut
    eye: Frame
    object: Frame
    sky_frame: Literal["world-sky", "sky-sky"]
    arcball: bool


class StateReply(BaseModel):
    state: StateOut


class StateMessageReply(BaseModel):
    state: StateOut
    message: str = Field(description="what happened, and what a drag does now")


_DEFAULT = S.state_to_dict(S.default_state())


class DragBody(Body):
    model_config = ex({"state": _DEFAULT, "viewport": {"width": 640, "height": 480}, "button": "left",
                       "from": [200, 240], "to": [220, 230]})
    state: State
    viewport: Viewport
    button: Literal["left", "right", "middle"]
    from_: Pixel = Field(alias="from")
    to: Pixel
    translation_scale: Optional[Num] = Field(
        None, description="eye units per pixel for translations; send the one a drag started with "
                          "to keep it through a z-drag (default: the arcball's, else 0.01)")
    fovy_deg: Optional[Num] = Field(None, description="vertical field of view; default the course's")


class KeyBody(Body):
    model_config = ex({"state": _DEFAULT, "key": "v"})
    state: State
    key: Literal["v", "o", "m", "a"] = Field(description="v: cycle eye, o: cycle object, "
                                                         "m: world-sky / sky-sky, a: arcball on/off")


@router.get("/default", response_model=StateReply, summary="the initial scene",
            responses={200: {"content": {"application/json": {"example": {"state": _DEFAULT}}}}})
async def default() -> dict:
    """The sky camera at (0, 0.25, 4) looking down −z, the two cubes side by side in front of it."""
    return {"state": S.state_to_dict(S.default_state())}


@operation("/scene/drag", DragBody, StateMessageReply, summary="one mouse motion event on the scene",
           batch=False, tag=TAG)
def drag(body: DragBody) -> dict:
    """Move the current object as the course does: a cube moved from elsewhere uses
    ``arcball_on_object``; an object moved while it is the eye, ``ego``; the sky seen from
    the sky, ``arcball_on_world`` (world-sky) or ``ego`` (sky-sky). The sky cannot be moved
    while the eye is a cube: the state comes back unchanged, with a message."""
    res = S.drag(body.state.to_core(), body.viewport.width, body.viewport.height, body.button,
                 body.from_, body.to, translation_scale=body.translation_scale, fovy_deg=body.fovy_deg)
    return {"state": S.state_to_dict(res.state), "message": res.message}


@operation("/scene/key", KeyBody, StateMessageReply, summary="a key press: v, o, m or a", batch=False, tag=TAG)
def key(body: KeyBody) -> dict:
    """``v`` cycles the eye (sky, cube 1, cube 2), ``o`` the object to move, ``m`` toggles the sky
    camera's frame (world-sky / sky-sky), ``a`` the arcball."""
    state, message = S.key(body.state.to_core(), body.key)
    return {"state": S.state_to_dict(state), "message": message}

"""POST /render and /render/interpolation (filled in by the renderer issue)."""

from fastapi import APIRouter

router = APIRouter()

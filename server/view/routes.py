"""The WebSocket /view (filled in by the live-view issue)."""

from fastapi import APIRouter

router = APIRouter()

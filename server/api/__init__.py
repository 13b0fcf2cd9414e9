"""The REST API v1 routers (see ../shared/API.md)."""

from fastapi import APIRouter

router = APIRouter()

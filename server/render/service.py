"""The render service: one GL thread fed by a bounded queue (renderer issue)."""


class RenderService:
    def __init__(self, settings):
        self.settings = settings

    async def close(self) -> None:
        pass

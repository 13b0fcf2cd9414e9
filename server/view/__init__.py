"""The live lecture view: the WebSocket ``/api/v1/view`` (docs/view-protocol.md).

- ``protocol.py`` -- the client messages, checked one by one (pure);
- ``session.py``  -- one connection's scene: applies drags, keys and states
  with ``quat_core.scene`` (pure);
- ``stream.py``   -- the connection loop: input merged while a frame is made,
  one frame in flight, JPEG while moving and a PNG still after;
- ``routes.py``   -- the endpoint.
"""

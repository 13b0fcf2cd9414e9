"""The live lecture view: the WebSocket ``/api/v1/view`` (docs/view-protocol.md).

One module per job; each talks to the next through a small typed door:

- ``protocol.py``   -- the client messages, checked one by one, the hello, the
  frame layout and every close code (pure);
- ``connection.py`` -- the only WebSocket code: a size-checked receive, one
  ordered send queue and close, behind the ``Outbox`` protocol;
- ``session.py``    -- one connection's scene: applies drags, keys and states
  with ``quat_core.scene`` (pure);
- ``scheduler.py``  -- what to send and when (moving, still, note) and the frame
  budget (``budget.py``), without sockets;
- ``stream.py``     -- a viewer's connection: the four above and the renderer;
- ``rooms.py``      -- presenting: rooms and keys, over an ``Outbox`` and a callback;
- ``broker.py``     -- the ``Broker`` protocol (in memory or Redis) and ``Post``, data only;
- ``follow.py``     -- a follower's connection, on the same ``Connection``;
- ``routes.py``     -- the endpoint.
"""

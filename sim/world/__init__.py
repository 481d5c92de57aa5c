"""The simulated robot in its arena: ``pioneer`` the Pioneer 3-DX's numbers, ``robot`` its pymunk
body, ``arena`` the arena files (``arenas/*.json``), ``physics`` the pymunk world and its
collision count, ``geometry`` wall segments and vectorised ray casting, ``clearance`` the
body-to-wall distance, ``laser``, ``sonar`` and ``sensors`` the sensing (``scan`` the same
compiled), ``limiter`` the host's safety limiter. Imports nothing of sim/ outside this package."""

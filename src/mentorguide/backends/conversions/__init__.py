"""Pure message conversions per middleware (to_* / from_*), tested round trip.

One module per middleware: :mod:`.zenoh` (JSON payloads, key expressions) and
:mod:`.ros` (goal fields of MENTOR-1's actions, SSML for ``/sol``). Neither imports its
middleware, so both are usable and tested without it.
"""

__all__: list[str] = []

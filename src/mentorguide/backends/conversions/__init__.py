"""Pure message conversions per middleware (to_* / from_*), tested round trip."""

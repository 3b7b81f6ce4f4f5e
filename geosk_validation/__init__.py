"""Independent references (Orekit via orekit-jpype, a JPL binary ephemeris reader) that the tests and benchmarks
compare the propagator against. Test oracles, not part of the runtime package: the wheel does not ship them, and
they run from a checkout (``pip install -e ".[validation]"``; tests/test_orekit_validation.py, docs/validation.md)."""

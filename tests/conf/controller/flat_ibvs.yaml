# The test controller of tests/controller_for_tests.py (plugins=[controller_for_tests]).
name: flat_ibvs
gain: 0.3
max_translation: 0.05

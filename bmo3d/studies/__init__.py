"""Benchmark studies: small, seeded experiments that measure one design choice and print a table.

- :mod:`bmo3d.studies.adaptive_step`: adaptive BMO steps against fixed ones on the 3-peaks function.
"""

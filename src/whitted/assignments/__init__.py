"""Course assignments: starter projects, hidden tests, local and Gradescope grading, sandboxed student code.

One module per idea:

- ``spec``     the assignment spec (TOML): functions students write, scenes, points, thresholds, limits;
- ``stubs``    ``ast`` surgery: a function's body replaced by a stub, or by the student's version;
- ``cases``    the unit tests of each function: random inputs with edge cases, calls, comparisons;
- ``data``     the test data ``make`` writes (inputs, the reference's answers, reference images);
- ``make``     ``whitted assignment make``: the starter project and the staff's hidden folder;
- ``sandbox``  child processes with time, memory and output limits, no network, hidden paths covered;
- ``runner``   the child's own script (copied into each sandbox);
- ``grade``    ``whitted assignment grade``: results.json, report.html, report.txt;
- ``local``    the starter's visible tests, in the student's process;
- ``commands`` the ``assignment`` subcommand (``register(subparsers)``).

The tracer never imports this package.
"""

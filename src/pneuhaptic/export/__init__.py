"""The controller exported to C99: code generation, compilation and verification.

* :mod:`.codegen`: ``pneuhaptic_ctrl.c``/``.h`` from the C template (``templates/``) and
  the Python kernel's layouts and parameters;
* :mod:`.build`: compile with the system C compiler (strict C99, ``-ffp-contract=off``)
  and load with cffi;
* :mod:`.verify`: replay logs through the C library and the Python kernel;
* :mod:`.inloop`: the twin driven by the compiled C controller (Table 1 cells).

See ``docs/embedded.md``.
"""

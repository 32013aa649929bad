"""The pythonfmu slave module of a fiac FMU: loads the FMU's own code, by path, under private names.

``build_fmu.py`` copies this file unchanged into each FMU as ``resources/<model>_<digest>.py``
and writes that name into ``resources/slavemodule.txt`` (``<model>`` is the model identifier,
``<digest>`` a hash of everything in ``resources/``). It is the only module pythonfmu imports by
name. Everything else the FMU runs (its wrapper ``<model>.py``, ``fiac_fmi.py``, the core in
``core/`` and pythonfmu's runtime in ``pythonfmu/``) is imported from this file's folder as
submodules of a private package named after the slave module and the folder, so that neither the
host's modules (another ``fiac``, another ``pythonfmu``), nor another FMU, nor another copy of this
FMU in another folder can stand in for them, whatever was imported before.

What pythonfmu 0.7's binary does at each fmi2Instantiate, and what this file does about it:

* It inserts ``resources/`` at the front of ``sys.path`` and imports the slave module by name: a
  module of that name already in ``sys.modules`` would be used instead of this folder's file. So
  once the binary has its class, this module leaves ``sys.modules`` again (the next instance
  imports the file of its own folder), and the ``sys.path`` entry is removed at once (the host's
  own imports must not find the FMU's packages).
* It then executes this file's text a second time in the module's namespace, with a separate
  dictionary for the local names, looks there for the one class derived from a class named
  Fmi2Slave (the name :data:`slave_class` is bound to) and takes that name from the module.
  Nothing else at the top level may be such a class, and nothing here may raise.
* That lookup releases one reference to the module's namespace that it does not own (a
  ``Py_DECREF`` of the borrowed ``PyModule_GetDict``); once the count reaches zero the namespace
  is freed while still in use, and the host's heap is corrupted later. Each execution of this
  file therefore leaves one reference to its namespace in the private package
  (:data:`NAMESPACES`), which outlives every instance: two per instantiation, one released.
"""

import hashlib
import importlib
import importlib.machinery
import importlib.util
import os
import sys

#: Attribute of the private package holding the namespaces this file ran in (see above).
NAMESPACES = "_slave_module_namespaces"


def private_package(resources: str, slave_module: str) -> object:
    """The FMU's code in the folder ``resources`` as a package of its own (created once per
    folder): its name is ``slave_module`` and a digest of the folder's path."""
    digest = hashlib.sha256(os.fsencode(resources)).hexdigest()[:12]
    name = f"{slave_module}_{digest}"
    package = sys.modules.get(name)
    if package is None:
        spec = importlib.machinery.ModuleSpec(name, None, is_package=True)
        spec.submodule_search_locations = [resources]
        package = importlib.util.module_from_spec(spec)
        sys.modules[name] = package
    return package


_resources = os.path.dirname(os.path.abspath(__file__))
_model = __name__.rpartition("_")[0]
_package = private_package(_resources, __name__)
slave_class = getattr(importlib.import_module(f"{_package.__name__}.{_model}"), _model)
_package.__dict__.setdefault(NAMESPACES, []).append(globals())
if sys.path and os.path.normpath(sys.path[0]) == _resources:
    del sys.path[0]
if locals() is not globals():  # the binary's second execution: its class lookup
    sys.modules.pop(__name__, None)

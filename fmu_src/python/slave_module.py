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
  dictionary for the local names, looks there for a class derived from a class named Fmi2Slave
  and takes the class of that name from the module: :data:`slave_class`, the FMU's own class,
  bound when the module was imported. Nothing here may raise.
* That lookup keeps every class it inspects alive for good (it leaks a list of each one's
  bases), and with it all the FMU's modules, one copy per folder: so the second execution binds
  ``slave_class`` to an empty stand-in derived from a class named Fmi2Slave (one per folder),
  which is all the lookup needs to see.
* After the lookup it releases a reference to the module's namespace that it does not own (a
  ``Py_DECREF`` of the borrowed ``PyModule_GetDict``), so the count falls one below the
  references held (measured: it reached zero at the first instantiation while a function of
  this module still held the namespace; a module kept in ``sys.modules`` would be left with a
  freed namespace). The second execution therefore adds that one reference.

Packages of folders that no longer exist are dropped from ``sys.modules`` (and their folders'
finders from ``sys.path_importer_cache``) when the next folder is loaded: hosts such as
``fmpy.simulate_fmu`` extract every run into a new folder. Instances still alive keep the code
they use.
"""

import ctypes
import hashlib
import importlib
import importlib.machinery
import importlib.util
import os
import sys


def drop_deleted_folders(slave_module: str) -> None:
    """Remove the private packages of ``slave_module`` whose folder no longer exists, with
    their submodules, from ``sys.modules`` and their finders from ``sys.path_importer_cache``."""
    deleted = {name: next(iter(module.__path__)) for name, module in sys.modules.items()
               if name.startswith(f"{slave_module}_") and "." not in name
               and not os.path.isdir(next(iter(module.__path__)))}
    for name in [n for n in sys.modules if n.split(".")[0] in deleted]:
        del sys.modules[name]
    for folder in deleted.values():
        for path in [p for p in sys.path_importer_cache if p.startswith(folder)]:
            del sys.path_importer_cache[path]


def private_package(resources: str, slave_module: str) -> object:
    """The FMU's code in the folder ``resources`` as a package of its own (created once per
    folder): its name is ``slave_module`` and a digest of the folder's path."""
    name = f"{slave_module}_{hashlib.sha256(os.fsencode(resources)).hexdigest()[:12]}"
    package = sys.modules.get(name)
    if package is None:
        drop_deleted_folders(slave_module)
        spec = importlib.machinery.ModuleSpec(name, None, is_package=True)
        spec.submodule_search_locations = [resources]
        package = importlib.util.module_from_spec(spec)
        sys.modules[name] = package
    return package


if locals() is globals():  # the module's import (by the binary, or by build_fmu.py)
    _resources = os.path.dirname(os.path.abspath(__file__))
    _model = __name__.rpartition("_")[0]
    _package = private_package(_resources, __name__)
    slave_class = getattr(importlib.import_module(f"{_package.__name__}.{_model}"), _model)
    if sys.path and os.path.normpath(sys.path[0]) == _resources:
        del sys.path[0]
else:  # the binary's second execution: its class lookup
    slave_class = _package.__dict__.setdefault(
        "_class_lookup_stand_in", type("ClassLookupStandIn", (type("Fmi2Slave", (), {}),), {}))
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))
    sys.modules.pop(__name__, None)

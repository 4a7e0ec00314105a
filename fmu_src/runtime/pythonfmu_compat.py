"""What pythonfmu 0.7's own binary (the build's fallback without a C compiler) needs of the slave.

That binary decrements its references to a failed slave, its log queue and its class twice, and steals a
reference to the slave module's ``__dict__`` per instantiation. The extra references kept here keep those
objects alive. Our binary does not need them: ``use_own_binary()`` (called by the bootstrap, which only our
binary calls) switches them off.
"""
import sys
from typing import Any, List

from pythonfmu.enums import Fmi2Status

_OWN_BINARY = False
_KEEP_ALIVE: List[Any] = []
_MODULE_DICT_PINS: List[Any] = []
_PIN_BUFFER = 64


def use_own_binary():
    """Our binary loaded the runtime: none of the workarounds below apply."""
    global _OWN_BINARY
    _OWN_BINARY = True


def own_binary() -> bool:
    return _OWN_BINARY


def _pin_module_dict(module_name: str, count: int = 1):
    module = sys.modules.get(module_name)
    if module is not None:
        _MODULE_DICT_PINS.extend([module.__dict__] * count)


def pin_class_module(module_name: str):
    """At the definition of a slave class: references to its module's ``__dict__`` for the first instances."""
    module = sys.modules.get(module_name)
    if not _OWN_BINARY and module is not None and not any(d is module.__dict__ for d in _MODULE_DICT_PINS):
        _pin_module_dict(module_name, _PIN_BUFFER)


def pin_instance_module(module_name: str):
    """At every instantiation: one more reference to the slave module's ``__dict__``."""
    if not _OWN_BINARY:
        _pin_module_dict(module_name)


def log_and_keep_alive(slave, exc: Exception):
    """Before ``exc`` reaches pythonfmu's binary (which reports it as fmi2Fatal): log it, and keep the objects
    that binary releases twice alive. Nothing with our binary (the binding logs the error)."""
    if not _OWN_BINARY:
        slave.log(str(exc), Fmi2Status.error)
        _KEEP_ALIVE.append((slave, slave, slave.log_queue, slave.log_queue, type(slave), type(slave)))

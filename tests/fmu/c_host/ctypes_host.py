"""A Python host of any version with ctypes alone: fmi2Instantiate of one FMU; prints "instance"
or "NULL", then each message the FMU logged (status, text), one a line.

    python ctypes_host.py UNZIPPED_FMU MODEL_IDENTIFIER GUID
"""
import ctypes
import sys
from pathlib import Path

directory, model, guid = Path(sys.argv[1]).resolve(), sys.argv[2], sys.argv[3]
lib = ctypes.CDLL(str(directory / "binaries" / "linux64" / f"{model}.so"))
messages = []
# the FMU logs ("%s", text): the one variadic argument read as a sixth pointer (x86-64 passes it so)
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                          ctypes.c_char_p)


def log(env, name, status, category, fmt, text):
    messages.append((status, (text if fmt == b"%s" else fmt).decode()))


class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocate", ctypes.c_void_p), ("free", ctypes.c_void_p),
                ("step_finished", ctypes.c_void_p), ("environment", ctypes.c_void_p)]


libc = ctypes.CDLL(None)
logger = LOGGER(log)
callbacks = Callbacks(logger, ctypes.cast(libc.calloc, ctypes.c_void_p), ctypes.cast(libc.free, ctypes.c_void_p),
                      None, None)
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p,
                                ctypes.c_int, ctypes.c_int]
instance = lib.fmi2Instantiate(b"host", 1, guid.encode(), (directory / "resources").as_uri().encode(),
                               ctypes.byref(callbacks), 0, 0)
print("instance" if instance else "NULL")
for status, text in messages:
    print(status, text)

"""A minimal ctypes binding of an FMI 2.0 Co-Simulation binary, for calling
it the wrong way on purpose (fmpy's wrappers check arguments first)."""

import ctypes as C

fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal = range(5)
fmi2ModelExchange, fmi2CoSimulation = 0, 1
fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated = range(4)

# The logger is variadic in C; on x86-64 a fixed-argument callback receives
# the first variadic argument correctly, and the FMU always passes "%s" and
# one string.
LOGGER = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.c_char_p)


class Callbacks(C.Structure):
    _fields_ = [
        ("logger", LOGGER),
        ("allocateMemory", C.c_void_p),
        ("freeMemory", C.c_void_p),
        ("stepFinished", C.c_void_p),
        ("componentEnvironment", C.c_void_p),
    ]


class Binary:
    """The FMU's shared library, with the argument types of fmi2Functions.h."""

    def __init__(self, so_path):
        self.lib = C.CDLL(str(so_path))
        self.messages = []  # (environment, instance, status, category, text)

        def log(env, name, status, category, fmt, arg):
            text = arg.decode() if fmt == b"%s" and arg is not None else (fmt or b"").decode()
            self.messages.append((env, (name or b"").decode(), status, (category or b"").decode(), text))

        self._logger = LOGGER(log)
        self.callbacks = Callbacks(self._logger, None, None, None, C.c_void_p(0xE0E0))
        L, vp, sz = self.lib, C.c_void_p, C.c_size_t
        vr_p, real_p, int_p = C.POINTER(C.c_uint), C.POINTER(C.c_double), C.POINTER(C.c_int)
        sig = {
            "fmi2Instantiate": (vp, [C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, vp, C.c_int, C.c_int]),
            "fmi2FreeInstance": (None, [vp]),
            "fmi2SetDebugLogging": (C.c_int, [vp, C.c_int, sz, C.POINTER(C.c_char_p)]),
            "fmi2SetupExperiment": (C.c_int, [vp, C.c_int, C.c_double, C.c_double, C.c_int, C.c_double]),
            "fmi2EnterInitializationMode": (C.c_int, [vp]),
            "fmi2ExitInitializationMode": (C.c_int, [vp]),
            "fmi2Terminate": (C.c_int, [vp]),
            "fmi2Reset": (C.c_int, [vp]),
            "fmi2GetReal": (C.c_int, [vp, vr_p, sz, real_p]),
            "fmi2SetReal": (C.c_int, [vp, vr_p, sz, real_p]),
            "fmi2GetInteger": (C.c_int, [vp, vr_p, sz, int_p]),
            "fmi2SetInteger": (C.c_int, [vp, vr_p, sz, int_p]),
            "fmi2SetString": (C.c_int, [vp, vr_p, sz, C.POINTER(C.c_char_p)]),
            "fmi2GetBoolean": (C.c_int, [vp, vr_p, sz, int_p]),
            "fmi2DoStep": (C.c_int, [vp, C.c_double, C.c_double, C.c_int]),
            "fmi2CancelStep": (C.c_int, [vp]),
            "fmi2GetBooleanStatus": (C.c_int, [vp, C.c_int, int_p]),
            "fmi2GetRealStatus": (C.c_int, [vp, C.c_int, real_p]),
            "fmi2GetStatus": (C.c_int, [vp, C.c_int, int_p]),
            "fmi2GetIntegerStatus": (C.c_int, [vp, C.c_int, int_p]),
            "fmi2GetStringStatus": (C.c_int, [vp, C.c_int, C.POINTER(C.c_char_p)]),
            "fmi2GetFMUstate": (C.c_int, [vp, C.POINTER(vp)]),
            "fmi2SetFMUstate": (C.c_int, [vp, vp]),
            "fmi2FreeFMUstate": (C.c_int, [vp, C.POINTER(vp)]),
            "fmi2SerializedFMUstateSize": (C.c_int, [vp, vp, C.POINTER(sz)]),
            "fmi2SerializeFMUstate": (C.c_int, [vp, vp, C.c_char_p, sz]),
            "fmi2DeSerializeFMUstate": (C.c_int, [vp, C.c_char_p, sz, C.POINTER(vp)]),
            "fmi2GetDirectionalDerivative": (C.c_int, [vp, vr_p, sz, vr_p, sz, real_p, real_p]),
        }
        for name, (res, args) in sig.items():
            f = getattr(L, name)
            f.restype, f.argtypes = res, args

    def __getattr__(self, name):
        return getattr(self.lib, name)

    def instantiate(self, guid, name=b"test", fmu_type=fmi2CoSimulation, logging_on=1, callbacks=True):
        cb = C.byref(self.callbacks) if callbacks else None
        return self.lib.fmi2Instantiate(name, fmu_type, guid, b"file:///tmp", cb, 0, logging_on)

    def errors(self):
        return [m for m in self.messages if m[2] == fmi2Error]


def vrs(*xs):
    return (C.c_uint * len(xs))(*xs)


def reals(*xs):
    return (C.c_double * len(xs))(*xs)


def ints(*xs):
    return (C.c_int * len(xs))(*xs)

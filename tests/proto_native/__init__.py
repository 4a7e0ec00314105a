"""A stand-in for the library's native entries and the ahead-of-time object (test support, until they land):
standin.c gives the native ABI over the feasibility prototype's AOT objects, standin_plan.py the plans.

    obj = native_object(tmpdir)          # the relocatable object the FMU binary links
    os.environ[ENV] = str(PLAN)          # the builder (and the build's prebuilt plan) use the stand-in
"""
import shutil
import subprocess
from pathlib import Path

HERE = Path(__file__).resolve().parent
PLAN = HERE / "standin_plan.py"
ENV = "ANCF_FMU_NATIVE_STANDIN"
PROTO_OBJECTS = Path("/work/proto/native/build/generic")
OBJECTS = ("ancf_step.o", "ancf_init.o", "ancf_sizes.o", "numba_rt.o")


def available() -> bool:
    return all((PROTO_OBJECTS / o).is_file() for o in OBJECTS + ("controller.o",))


def native_object(dest: Path, cc: str = "cc") -> Path:
    """dest/proto_native.o: standin.c and the prototype's objects in one relocatable object."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    controller = dest / "controller_proto.o"
    subprocess.run(["objcopy", "--redefine-sym", "ancf_controller_step=proto_controller_step",
                    str(PROTO_OBJECTS / "controller.o"), str(controller)], check=True)
    shim = dest / "standin.o"
    subprocess.run([cc, "-O2", "-fPIC", "-Wall", "-c", str(HERE / "standin.c"), "-o", str(shim)], check=True)
    out = dest / "proto_native.o"
    subprocess.run([shutil.which("ld") or "ld", "-r", "-o", str(out), str(shim), str(controller),
                    *(str(PROTO_OBJECTS / o) for o in OBJECTS)], check=True)
    return out

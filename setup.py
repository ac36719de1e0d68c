"""pip install . (or pip install --no-build-isolation .): the nlinkrl Python package with its
native extension and the LibTorch plugin it opens for TorchScript files, built by this
repository's CMake (Debian's LibTorch, Eigen, pybind11-dev;
tools/setup.sh installs them). Nothing is downloaded: the build needs only Debian's
python3-setuptools (there is deliberately no pyproject.toml, whose isolated build would fetch
setuptools from an index).

The CMake build folder is $NLINKRL_BUILD_DIR when set (an existing build is reused, only the
module's target is brought up to date), else build/pip/ in this repository."""
import glob
import os
import re
import shutil
import subprocess

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = os.path.dirname(os.path.abspath(__file__))


def version():
    with open(os.path.join(ROOT, "CMakeLists.txt")) as f:
        return re.search(r"project\(nlinkrl VERSION ([0-9.]+)", f.read()).group(1)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = os.environ.get("NLINKRL_BUILD_DIR") or os.path.join(ROOT, "build", "pip")
        if not os.path.exists(os.path.join(build, "CMakeCache.txt")):
            generator = ["-G", "Ninja"] if shutil.which("ninja") else []
            subprocess.check_call(["cmake", "-S", ROOT, "-B", build, *generator,
                                   "-DCMAKE_BUILD_TYPE=" + os.environ.get("CMAKE_BUILD_TYPE", "Release")])
        jobs = os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL") or str(os.cpu_count() or 1)
        # The module and the LibTorch plugin it opens on first use (TorchScript files).
        subprocess.check_call(["cmake", "--build", build, "--target", "nlinkrl_python", "nlinkrl_torch_plugin",
                               "-j", jobs])
        built = glob.glob(os.path.join(build, "python", "nlinkrl", "_nlinkrl*.so"))
        if len(built) != 1:
            raise RuntimeError(f"nlinkrl: expected one _nlinkrl*.so in {build}/python/nlinkrl, found {built}")
        target = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(target), exist_ok=True)
        shutil.copyfile(built[0], target)
        plugin = os.path.join(build, "libnlinkrl_torch.so")  # beside the module: found there first
        shutil.copyfile(plugin, os.path.join(os.path.dirname(target), "libnlinkrl_torch.so"))


setup(
    name="nlinkrl",
    version=version(),
    description="N-link inverted pendulum on a cart: a native batched environment, Gymnasium and "
                "Stable-Baselines3 adapters, and nlinkrl's policy files",
    python_requires=">=3.9",
    packages=["nlinkrl"],
    package_dir={"nlinkrl": "src/python/nlinkrl"},
    package_data={"nlinkrl": ["py.typed", "*.pyi"]},
    ext_modules=[Extension("nlinkrl._nlinkrl", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    install_requires=["numpy"],
    extras_require={"gymnasium": ["gymnasium>=1.0"], "sb3": ["stable-baselines3>=2.4", "gymnasium>=1.0"]},
    entry_points={"gymnasium.envs": ["nlinkrl = nlinkrl.gym:register_envs"]},
    zip_safe=False,
)

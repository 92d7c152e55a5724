from os import PathLike
from typing import Any, Mapping, Sequence

import numpy as np
import numpy.typing as npt

__version__: str
OUTPUTS: tuple[str, ...]
JOINT_OUTPUTS: tuple[str, ...]

class FlexsaError(Exception):
    exit_code: int
    def __init__(self, message: str, exit_code: int) -> None: ...

class StudyError(FlexsaError, ValueError): ...
class RunError(FlexsaError, RuntimeError): ...

class ResultDict(dict[str, Any]):
    problem: Mapping[str, Any]
    def to_df(self) -> list[Any]: ...

Problem = Mapping[str, Any]
Study = Mapping[str, Any] | str | PathLike[str]

def analyze(
    problem: Problem,
    Y: npt.ArrayLike,
    calc_second_order: bool = True,
    num_resamples: int = 1000,
    conf_level: float = 0.95,
    print_to_console: bool = False,
    seed: int | np.random.Generator | None = None,
    estimator: str = "salib",
) -> ResultDict: ...
def sample(
    problem: Problem,
    N: int,
    calc_second_order: bool = True,
    scramble: bool = False,
    skip_values: int = 0,
    seed: int | None = None,
) -> npt.NDArray[np.float64]: ...
def simulate(study: Study | None = None, **fields: float | int | str | bool) -> dict[str, Any]: ...
def simulate_many(
    rows: npt.ArrayLike,
    fields: Sequence[str] | str,
    study: Study | None = None,
    threads: int | None = None,
) -> npt.NDArray[np.float64]: ...
def run(
    study: Study,
    store: str | PathLike[str] | None = None,
    threads: int | None = None,
    fresh: bool = False,
) -> dict[str, Any]: ...
def load_store(path: str | PathLike[str]) -> Any: ...

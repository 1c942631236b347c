import ast
import pathlib

import core.trajectory as trajectory


def test_all_names_exist():
    for name in trajectory.__all__:
        assert hasattr(trajectory, name), name


def test_core_trajectory_imports_no_web_code():
    banned = {"server", "fastapi", "starlette", "pydantic", "uvicorn", "viser"}
    root = pathlib.Path(trajectory.__file__).parent
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            assert not {n.split(".")[0] for n in names} & banned, path

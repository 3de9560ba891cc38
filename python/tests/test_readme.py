"""The Python examples of the README and the manual (docs/python.md) run as written, from the
repository's root."""
import os
import re

from conftest import REPO


def test_readme_python_example_runs(capsys):
    text = (REPO / "README.md").read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        exec(compile(block, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    out = capsys.readouterr().out
    assert "granpack.Frame(N=200" in out and "'key': 'frame'" in out


def undefined_names(block):
    """Names a code block reads at its top level without importing or assigning them."""
    import ast
    import builtins

    tree = ast.parse(block)
    defined = set(dir(builtins))
    used = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            defined.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, ast.Name):
            if isinstance(node.ctx, ast.Store):
                defined.add(node.id)
            else:
                used.append(node.id)
    return sorted(set(used) - defined)


def test_the_manual_opens_with_the_readme_example():
    # The README's example runs above; the manual's first block is the same text.
    first = lambda name: re.search(r"```python\n(.*?)```", (REPO / name).read_text(), re.S).group(1)
    assert first("docs/python.md") == first("README.md")


def test_every_python_block_of_the_manual_imports_what_it_uses():
    # The Dask example once used glob without importing it. The other blocks continue the
    # first (they use its granpack and frame objects), so they are read after it.
    text = (REPO / "docs" / "python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 3
    dask = next(b for b in blocks if "analyse_many" in b)
    assert undefined_names(dask) == [], undefined_names(dask)
    # The others, as one program after the first: only the placeholder objects they name.
    program = "\n".join(b for b in blocks if b is not dask)
    placeholders = {"universe", "pipeline", "freud_box", "points", "radii", "atoms"}
    assert set(undefined_names(program)) <= placeholders, undefined_names(program)

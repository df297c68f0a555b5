"""sampeff.io.find_mesh_files: the files that command-line files, folders and globs name."""

import os

from sampeff.io import MeshFile, find_mesh_files


def touch(root, *names):
    for name in names:
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("")


def rel(found, root):
    return [os.path.relpath(f.path, root) for f in found.files]


def test_folders_are_searched_recursively_in_sorted_order(tmp_path):
    touch(tmp_path, "b.obj", "a/z.glb", "a/b/c.PLY", "a.gltf", "notes.txt", "a/tex.png",
          "a/m.mtl", "a-b/x.obj")  # fmt: skip
    found = find_mesh_files([tmp_path])
    # by path components: the folder "a" before "a-b" and "a.gltf" ("a" < "a-b" < "a.gltf")
    assert rel(found, tmp_path) == ["a/b/c.PLY", "a/z.glb", "a-b/x.obj", "a.gltf", "b.obj"]
    assert all(f.folder == str(tmp_path) for f in found.files)
    assert found.skipped == []


def test_glob_narrows_the_files_of_folders_not_the_files_named(tmp_path):
    touch(tmp_path, "x_lod0.obj", "x_lod1.obj", "props/y_lod0.glb", "props/deep/z.obj")
    assert rel(find_mesh_files([tmp_path], glob="*_lod0.*"), tmp_path) == [
        "props/y_lod0.glb", "x_lod0.obj"]
    assert rel(find_mesh_files([tmp_path], glob="props/*.obj"), tmp_path) == [
        "props/deep/z.obj"]
    # a file named directly is kept, whatever its name
    named = find_mesh_files([tmp_path / "x_lod1.obj"], glob="*_lod0.*")
    assert named.files == [MeshFile(str(tmp_path / "x_lod1.obj"), str(tmp_path))]


def test_symlinks_are_followed_only_inside_the_folder(tmp_path):
    lib, other = tmp_path / "lib", tmp_path / "other"
    touch(lib, "a.obj", "sub/b.obj")
    touch(other, "secret.obj", "far/c.obj")
    (lib / "out.obj").symlink_to(other / "secret.obj")
    (lib / "far").symlink_to(other / "far")
    (lib / "alias").symlink_to(lib / "sub")  # inside: searched as sub/ already
    (lib / "sub" / "loop").symlink_to(lib)
    (lib / "broken.obj").symlink_to(lib / "gone.obj")
    (lib / "sub" / "x").mkdir()
    touch(lib, "hidden/d.obj")
    (lib / "sub" / "x" / "d_link.obj").symlink_to(lib / "hidden" / "d.obj")
    (lib / "sub" / "x" / "e_link.obj").symlink_to(lib / "elsewhere" / "e.obj")
    touch(lib, "elsewhere/e.obj")
    (lib / "zlink").symlink_to(lib / "elsewhere")  # its only file is found by its real path
    found = find_mesh_files([lib])
    # every file once, by its real path where it has one; a dangling link is kept for the
    # caller to report as missing
    assert rel(found, lib) == ["a.obj", "broken.obj", "elsewhere/e.obj", "hidden/d.obj",
                               "sub/b.obj"]  # fmt: skip
    reasons = {os.path.relpath(p, lib): r for p, r in found.skipped}
    assert reasons == {"out.obj": f"symlink leads out of {lib}",
                       "far": f"symlink leads out of {lib}"}  # fmt: skip
    # a link whose own name matches, to a file inside whose name does not: kept as the link
    touch(lib, "data/mesh.bin")
    (lib / "named.obj").symlink_to(lib / "data" / "mesh.bin")
    assert "named.obj" in rel(find_mesh_files([lib]), lib)


def test_patterns_files_missing_paths_and_duplicates(tmp_path, monkeypatch):
    touch(tmp_path, "lib/a.obj", "lib/b.obj", "lib/deep/c.glb", "lib/skip.txt")
    monkeypatch.chdir(tmp_path)
    found = find_mesh_files(["lib/*.obj", "lib/**/*.glb", "lib/a.obj", "missing.obj", "-",
                             "nomatch/*.obj"])  # fmt: skip
    assert [(f.path, f.folder) for f in found.files] == [
        ("lib/a.obj", "lib"), ("lib/b.obj", "lib"), ("lib/deep/c.glb", "lib"),
        ("missing.obj", "."), ("-", "."), ("nomatch/*.obj", "nomatch"),
    ]  # fmt: skip
    # a folder and a file in it: once
    assert len(find_mesh_files(["lib", "lib/b.obj"]).files) == 3

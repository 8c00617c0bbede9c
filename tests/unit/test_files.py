"""write_atomic: whole files, even with several writers at once."""

from concurrent.futures import ThreadPoolExecutor

from demcal.files import write_atomic


def test_writers_racing_on_one_file_each_replace_it_whole(tmp_path):
    """Two campaigns on one folder rewrite its results.json at once: through one shared
    temporary name, one writer's rename found the other's file gone."""
    path = tmp_path / "results.json"
    texts = [f"{k}" * 5000 for k in range(8)]

    def write(k):
        for _ in range(50):
            write_atomic(path, texts[k])

    with ThreadPoolExecutor(8) as pool:
        list(pool.map(write, range(8)))
    assert path.read_text() in texts
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]  # no temporary left


def test_the_file_gets_the_permissions_of_a_plain_write(tmp_path):
    plain = tmp_path / "plain.json"
    plain.write_text("{}")
    assert write_atomic(tmp_path / "results.json", "{}").stat().st_mode == plain.stat().st_mode

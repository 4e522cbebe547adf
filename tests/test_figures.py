"""Figures: drawing in a forked child, and the parent's fallback."""


def test_figures_drawn_by_a_forked_child_fall_back_to_the_parent(tmp_path):
    """Every other figure is drawn in a forked child; when the child fails, the parent draws its share."""
    import os

    from hand_design.study.outputs.figures import _draw_all

    parent = os.getpid()

    def draw(tag, fail_in_child):
        def run(result, path):
            if os.getpid() != parent and fail_in_child:
                raise RuntimeError("fails in the child only")
            path.write_text(f"{tag} {os.getpid() == parent}")
            return path

        return run

    for fail, expected in (
        (False, {"a": "True", "b": "False", "c": "True", "d": "False"}),
        (True, dict.fromkeys("abcd", "True")),
    ):
        out = tmp_path / str(fail)
        jobs = [(t, draw(t, fail and t == "b"), f"{t}.txt") for t in ("a", "b", "c", "d")]
        _draw_all(None, out, jobs)
        assert {p.stem: p.read_text().split()[1] for p in out.glob("*.txt")} == expected

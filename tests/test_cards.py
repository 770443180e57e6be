"""Task cards: constants with their docstrings are listed; a card and the gallery are generated."""

from ota_skill.tasks.cards import documented_constants, main


class _Example:
    LENGTH = 0.3
    """A length (m)."""
    LOW, HIGH = 1, 2
    """A range."""
    UNDOCUMENTED = 5


def test_documented_constants_in_source_order():
    assert documented_constants(_Example) == [
        ("LENGTH", "0.3", "A length (m)."), ("LOW", "1", "A range."), ("HIGH", "2", "A range.")]


def test_card_and_gallery_are_generated(tmp_path):
    assert main(["--out", str(tmp_path), "--tasks", "press_switch"]) == 0
    text = (tmp_path / "press_switch.md").read_text()
    assert "FLIP_THRESHOLD" in text and "Success Conditions" in text and "Not measured yet" in text
    for cam in ("front", "overhead", "wrist", "active"):
        assert (tmp_path / "images" / f"press_switch_{cam}.png").stat().st_size > 1000
    assert "[press_switch](press_switch.md)" in (tmp_path / "README.md").read_text()

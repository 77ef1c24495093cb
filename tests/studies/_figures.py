"""What the figure tests share: the bytes a PNG file starts with and the texts a figure shows."""

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
"""The first 8 bytes of every PNG file."""


def figure_texts(fig) -> list[str]:
    """Every non-empty visible text of ``fig``: titles, labels, ticks, annotations, legends."""
    import matplotlib.text

    return [t.get_text() for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text()]

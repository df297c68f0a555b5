"""The pictures wing: figures of a scored mesh (:mod:`.render`) and HTML pages (:mod:`.html`).

Both import matplotlib or build pages on demand; nothing here is imported by
``import sampeff``.
"""

"""File schemas (pydantic): one module per file kind, each translating TOML into the domain objects of
:mod:`roadheader.model`, :mod:`roadheader.motion` and :mod:`roadheader.cutting`, which check themselves."""

"""The swa model language: its grammar (``swa.lark``) and the parse tables made from it
(``swa_lalr.json``, written by ``python -m swa.lalr_table``), installed as package data of swa."""

from pathlib import Path

GRAMMAR = Path(__file__).with_name("swa.lark")
TABLES = Path(__file__).with_name("swa_lalr.json")

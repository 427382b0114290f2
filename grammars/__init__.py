"""The swa model language grammar (swa.lark), installed as package data of swa."""

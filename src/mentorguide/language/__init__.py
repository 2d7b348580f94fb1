"""The scenario language: tags in spoken text, parsed with lark into typed actions."""

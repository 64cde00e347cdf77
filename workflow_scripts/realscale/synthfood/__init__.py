"""The embedded ``synthfood`` dataset: procedural foods at true scale (metres, mL)."""

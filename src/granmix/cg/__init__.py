"""granmix.cg"""

"""granmix.figures"""

"""granmix.rheology"""

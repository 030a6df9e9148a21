"""granmix.campaign"""

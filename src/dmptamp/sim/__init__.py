"""dmptamp.sim"""

"""dmptamp.baselines"""

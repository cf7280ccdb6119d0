"""dmptamp.experiments"""

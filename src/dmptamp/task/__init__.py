"""dmptamp.task"""

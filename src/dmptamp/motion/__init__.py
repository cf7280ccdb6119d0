"""dmptamp.motion"""

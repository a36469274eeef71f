// Shows the predicted grasp of a GraspPredictor: its likelihoods on screen, and the hand rig
// posed by the grasp templates (set mapping and rigRoot on the GraspPredictor).
using Handpose.Runtime.Unity;
using UnityEngine;

public sealed class VrGraspDemo : MonoBehaviour
{
    public GraspPredictor predictor;

    private void OnGUI()
    {
        if (predictor == null || predictor.Likelihoods == null) return;
        GUILayout.Label("predicted: " + predictor.MostLikelyName);
        for (int c = 0; c < predictor.Likelihoods.Length; ++c)
            GUILayout.Label(c + ": " + predictor.Likelihoods[c].ToString("0.00"));
    }
}
